#include "host/cli/args.h"

#include <cmath>
#include <cstdlib>

#include "compute/error.h"

namespace dg::cli {

ArgParser::ArgParser(std::string command, std::string usage, std::string summary)
    : command_(std::move(command)), usage_(std::move(usage)), summary_(std::move(summary)) {}

void ArgParser::flag(const std::string& name, const std::string& doc) { opts_.push_back({name, "", doc, "", true}); }
void ArgParser::option(const std::string& name, const std::string& metavar, const std::string& doc,
                       std::string default_value) {
  opts_.push_back({name, metavar, doc, std::move(default_value), false});
}
void ArgParser::params(ParamTable& table) { tables_.push_back(&table); }

const ArgParser::Opt* ArgParser::find(const std::string& name) const {
  for (auto& o : opts_)
    if (o.name == name) return &o;
  return nullptr;
}

void ArgParser::parse(const std::vector<std::string>& args) {
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      help_ = true;
      continue;
    }
    if (a.size() > 1 && a[0] == '-' && !(a.size() > 1 && (std::isdigit(static_cast<unsigned char>(a[1])) || a[1] == '.'))) {
      std::string name, value;
      bool has_value = false;
      if (a.rfind("--", 0) == 0) {
        name = a.substr(2);
        if (auto eq = name.find('='); eq != std::string::npos) {
          value = name.substr(eq + 1);
          name = name.substr(0, eq);
          has_value = true;
        }
      } else {
        name = a.substr(1);  // short options: -o
      }
      if (const Opt* o = find(name)) {
        if (o->is_flag) {
          if (has_value) throw usage_error(command_ + ": --" + name + " takes no value");
          values_[name] = "1";
          continue;
        }
        if (!has_value) {
          if (i + 1 >= args.size()) throw usage_error(command_ + ": " + a + " needs a value (" + o->metavar + ")");
          value = args[++i];
        }
        values_[name] = value;
        continue;
      }
      bool found = false;
      for (ParamTable* t : tables_) {
        if (!t->has(name)) continue;
        if (!has_value) {
          if (i + 1 >= args.size()) throw usage_error(command_ + ": --" + name + " needs a value");
          value = args[++i];
        }
        t->set(name, value);
        found = true;
        break;
      }
      if (!found) throw usage_error(command_ + ": unknown option '" + a + "' (see dancegraph " + command_ + " --help)");
      continue;
    }
    positional_.push_back(a);
  }
}

bool ArgParser::has(const std::string& name) const { return values_.count(name) > 0; }

std::string ArgParser::get(const std::string& name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  if (const Opt* o = find(name)) return o->default_value;
  return {};
}

std::optional<std::string> ArgParser::maybe(const std::string& name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  return std::nullopt;
}

double ArgParser::get_double(const std::string& name, double min, double max) const {
  const std::string v = get(name);
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d))
    throw usage_error(command_ + ": --" + name + ": '" + v + "' is not a number");
  if (d < min || d > max)
    throw usage_error(command_ + ": --" + name + ": " + v + " is out of range [" + format_number(min) + ", " +
                      format_number(max) + "]");
  return d;
}

int ArgParser::get_int(const std::string& name, int min, int max) const {
  const double d = get_double(name, min, max);
  if (d != std::floor(d)) throw usage_error(command_ + ": --" + name + ": '" + get(name) + "' is not an integer");
  return static_cast<int>(d);
}

std::string ArgParser::help() const {
  std::string h = "usage: dancegraph " + usage_ + "\n\n" + summary_ + "\n\noptions:\n";
  for (auto& o : opts_) {
    std::string left = "--" + o.name + (o.is_flag ? "" : " " + o.metavar);
    char line[512];
    std::snprintf(line, sizeof line, "  %-24s %s%s\n", left.c_str(), o.doc.c_str(),
                  o.default_value.empty() ? "" : (" (default " + o.default_value + ")").c_str());
    h += line;
  }
  for (ParamTable* t : tables_) h += "\n" + t->group() + " parameters:\n" + t->help();
  h += "\nexit codes: 0 success, 1 bad input file, 2 usage error, 3 Vulkan/device error, 4 output not written, 130 interrupted\n";
  return h;
}

}  // namespace dg::cli
