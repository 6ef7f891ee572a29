#include "host/util/params.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "compute/error.h"

namespace dg {

std::string format_number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void ParamTable::add(const std::string& name, const std::string& unit, double min, double max, double* field,
                     const std::string& doc) {
  specs_.push_back({name, unit, min, max, doc, field, *field});
}
void ParamTable::add(const std::string& name, const std::string& unit, int min, int max, int* field,
                     const std::string& doc) {
  specs_.push_back({name, unit, double(min), double(max), doc, field, double(*field)});
}

bool ParamTable::has(const std::string& name) const {
  for (auto& s : specs_)
    if (s.name == name) return true;
  return false;
}

void ParamTable::set(const std::string& name, const std::string& value) {
  for (auto& s : specs_) {
    if (s.name != name) continue;
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    const std::string range = "[" + format_number(s.min) + ", " + format_number(s.max) + "]" + (s.unit.empty() ? "" : " " + s.unit);
    if (value.empty() || end == nullptr || *end != '\0' || !std::isfinite(v))
      throw usage_error("--" + name + ": '" + value + "' is not a number (valid: " + range + ")");
    if (v < s.min || v > s.max) throw usage_error("--" + name + ": " + value + " is out of range " + range);
    if (auto* pi = std::get_if<int*>(&s.target)) {
      if (v != std::floor(v)) throw usage_error("--" + name + ": '" + value + "' must be an integer");
      **pi = static_cast<int>(v);
    } else {
      *std::get<double*>(s.target) = v;
    }
    return;
  }
  throw usage_error("unknown option --" + name);
}

double ParamTable::get(const std::string& name) const {
  for (auto& s : specs_)
    if (s.name == name) {
      if (auto* pi = std::get_if<int*>(&s.target)) return **pi;
      return *std::get<double*>(s.target);
    }
  throw usage_error("unknown parameter " + name);
}

nlohmann::json ParamTable::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (auto& s : specs_) {
    j[s.name] = {{"value", get(s.name)}, {"unit", s.unit}, {"min", s.min}, {"max", s.max}, {"default", s.default_value}};
  }
  return j;
}

std::string ParamTable::help() const {
  std::string out;
  for (auto& s : specs_) {
    char line[512];
    std::snprintf(line, sizeof line, "  --%-22s %s (default %s%s, range %s..%s)\n", (s.name + " X").c_str(), s.doc.c_str(),
                  format_number(s.default_value).c_str(), s.unit.empty() ? "" : (" " + s.unit).c_str(),
                  format_number(s.min).c_str(), format_number(s.max).c_str());
    out += line;
  }
  return out;
}

}  // namespace dg
