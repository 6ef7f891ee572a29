#include "host/cli/args.h"

#include <algorithm>
#include <cctype>

#include "host/util/error.h"

namespace dg::cli {

std::string option_spelling(const std::string& name) { return (name.size() == 1 ? "-" : "--") + name; }

ArgParser::ArgParser(std::string command, std::string usage, std::string summary)
    : command_(std::move(command)), usage_(std::move(usage)), summary_(std::move(summary)) {}

void ArgParser::flag(const std::string& name, const std::string& doc) { opts_.push_back({name, "", doc, true}); }
void ArgParser::option(const std::string& name, const std::string& metavar, const std::string& doc) {
  opts_.push_back({name, metavar, doc, false});
}
void ArgParser::params(ParamTable table) { tables_.push_back(std::move(table)); }

const ArgParser::Opt* ArgParser::find(const std::string& name) const {
  for (auto& o : opts_)
    if (o.name == name) return &o;
  return nullptr;
}

ParamTable* ArgParser::table_of(const std::string& name) {
  for (ParamTable& t : tables_)
    if (t.has(name)) return &t;
  return nullptr;
}

namespace {
// "-5" and "-.5" are values, not options.
bool looks_like_option(const std::string& a) {
  return a.size() > 1 && a[0] == '-' && !std::isdigit(static_cast<unsigned char>(a[1])) && a[1] != '.';
}
}  // namespace

void ArgParser::parse(const std::vector<std::string>& args) {
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      help_ = true;
      continue;
    }
    if (!looks_like_option(a)) {
      positional_.push_back(a);
      continue;
    }
    std::string name = a.rfind("--", 0) == 0 ? a.substr(2) : a.substr(1), value;
    bool has_value = false;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    const Opt* o = find(name);
    ParamTable* t = o ? nullptr : table_of(name);
    if (!o && !t) throw usage_error(command_ + ": unknown option '" + a + "' (see dancegraph " + command_ + " --help)");
    const bool is_flag = o ? o->is_flag : t->find(name)->type == ParamType::Flag;
    if (is_flag && !has_value) value = "1";
    else if (!has_value) {
      if (i + 1 >= args.size()) throw usage_error(command_ + ": " + a + " needs a value" + (o ? " (" + o->metavar + ")" : ""));
      value = args[++i];
    } else if (o && o->is_flag) {
      throw usage_error(command_ + ": " + option_spelling(name) + " takes no value");
    }
    if (o) {
      values_[name] = value;
      continue;
    }
    try {
      t->set(name, value);
    } catch (const Error& e) {
      throw usage_error("--" + std::string(e.what()));  // the table names the parameter; the option is --name
    }
    given_params_.push_back(name);
  }
  for (const ParamTable& t : tables_) t.validate();
}

bool ArgParser::has(const std::string& name) const { return values_.count(name) > 0; }

std::string ArgParser::get(const std::string& name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  return {};
}

std::optional<std::string> ArgParser::maybe(const std::string& name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  return std::nullopt;
}

bool ArgParser::given(const std::string& param) const {
  return std::find(given_params_.begin(), given_params_.end(), param) != given_params_.end();
}

std::string ArgParser::help() const {
  std::string h = "usage: dancegraph " + usage_ + "\n\n" + summary_ + "\n\noptions:\n";
  for (auto& o : opts_) {
    const std::string left = option_spelling(o.name) + (o.is_flag ? "" : " " + o.metavar);
    char line[512];
    std::snprintf(line, sizeof line, "  %-24s %s\n", left.c_str(), o.doc.c_str());
    h += line;
  }
  for (const ParamTable& t : tables_) h += "\n" + t.group() + " parameters:\n" + t.help();
  h += "\nexit codes: 0 success, 1 bad input file, 2 usage error, 3 Vulkan/device error, 4 output not written,\n"
       "            70 internal error, 130 interrupted\n";
  return h;
}

}  // namespace dg::cli
