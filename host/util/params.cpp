#include "host/util/params.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "host/util/error.h"

namespace dg {

std::string format_number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

namespace {

// Integers as integers (a seed of 2147483647, not 2.14748e+09), other values as %g.
std::string format_value(const ParamSpec& s, double v) {
  if (s.type == ParamType::Integer) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(v));
    return buf;
  }
  return format_number(v);
}

std::string range_text(const ParamSpec& s) {
  switch (s.type) {
    case ParamType::Flag:
      return "on or off";
    case ParamType::Choice: {
      std::string c;
      for (auto& x : s.choices) c += (c.empty() ? "" : ", ") + (x.empty() ? std::string("\"\" (detect)") : x);
      return "one of " + c;
    }
    default:
      return std::string((s.checks & kZeroAllowed) ? "0 or " : "") + "[" + format_value(s, s.min) + ", " + format_value(s, s.max) + "]" + (s.unit.empty() ? "" : " " + s.unit);
  }
}

double number_of(const ParamSpec& s) {
  if (auto* pi = std::get_if<int*>(&s.target)) return **pi;
  if (auto* pd = std::get_if<double*>(&s.target)) return **pd;
  return 0;
}

}  // namespace

const ParamSpec* ParamTable::find(const std::string& name) const {
  for (auto& s : specs_)
    if (s.name == name) return &s;
  return nullptr;
}

void ParamTable::set(const std::string& name, const std::string& value) {
  const ParamSpec* s = find(name);
  if (!s) throw usage_error("unknown parameter " + name);
  if (s->type == ParamType::Flag) {
    if (value != "1" && value != "0" && value != "true" && value != "false")
      throw usage_error(name + ": '" + value + "' is not on or off (1, 0, true, false)");
    *std::get<bool*>(s->target) = value == "1" || value == "true";
    return;
  }
  if (s->type == ParamType::Choice) {
    *std::get<std::string*>(s->target) = value;
    check_value(*s);
    return;
  }
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || end == nullptr || *end != '\0' || !std::isfinite(v))
    throw usage_error(name + ": '" + value + "' is not a number (valid: " + range_text(*s) + ")");
  if ((v < s->min || v > s->max) && !(v == 0 && (s->checks & kZeroAllowed)))
    throw usage_error(name + ": " + value + " is out of range " + range_text(*s));
  if (auto* pi = std::get_if<int*>(&s->target)) {
    if (v != std::floor(v)) throw usage_error(name + ": '" + value + "' must be an integer");
    **pi = static_cast<int>(v);
  } else {
    *std::get<double*>(s->target) = v;
  }
  check_value(*s);
}

nlohmann::json ParamTable::get(const std::string& name) const {
  const ParamSpec* s = find(name);
  if (!s) throw usage_error("unknown parameter " + name);
  if (auto* pb = std::get_if<bool*>(&s->target)) return **pb;
  if (auto* ps = std::get_if<std::string*>(&s->target)) return **ps;
  return number_of(*s);
}

void ParamTable::check_value(const ParamSpec& s) const {
  if (s.type == ParamType::Choice) {
    const std::string& v = *std::get<std::string*>(s.target);
    for (auto& c : s.choices)
      if (c == v) return;
    throw usage_error(s.name + ": '" + v + "' is not " + range_text(s) + " (" + s.doc + ")");
  }
  if (s.type == ParamType::Flag) return;
  const double v = number_of(s);
  if ((v < s.min || v > s.max) && !(v == 0 && (s.checks & kZeroAllowed)))
    throw usage_error(s.name + ": " + format_value(s, v) + " is out of range " + range_text(s) + " (" + group_ + ")");
  const long long k = static_cast<long long>(v);
  if ((s.checks & kPowerOfTwo) && (k <= 0 || (k & (k - 1)) != 0))
    throw usage_error(s.name + ": " + format_value(s, v) + " must be a power of two (" + group_ + ")");
  if ((s.checks & kEven) && k % 2 != 0) throw usage_error(s.name + ": " + format_value(s, v) + " must be even (" + group_ + ")");
}

void ParamTable::validate() const {
  for (auto& s : specs_) check_value(s);
  for (auto& r : rules_) {
    const ParamSpec *a = find(r.a), *b = find(r.b);
    if (!a || !b) throw std::logic_error(std::string("parameter rule names an undeclared parameter: ") + r.a + ", " + r.b);
    if (r.kind == ParamRule::Exclusive) {
      if (*std::get<bool*>(a->target) && *std::get<bool*>(b->target))
        throw usage_error(group_ + " parameters " + a->name + " and " + b->name + " exclude each other");
      continue;
    }
    const double va = number_of(*a), vb = number_of(*b);
    const bool strict = r.kind == ParamRule::Below;
    if (strict ? va < vb : va <= vb) continue;
    throw usage_error(group_ + " parameter " + a->name + " (" + format_value(*a, va) + ") must be " +
                      (strict ? "below " : "at most ") + b->name + " (" + format_value(*b, vb) + ")");
  }
}

nlohmann::json ParamTable::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (auto& s : specs_) {
    if (s.type == ParamType::Real || s.type == ParamType::Integer) {
      j[s.name] = {{"value", get(s.name)}, {"unit", s.unit}, {"min", s.min}, {"max", s.max}, {"default", s.default_value}};
    } else {
      j[s.name] = {{"value", get(s.name)}, {"default", s.default_value}};
      if (s.type == ParamType::Choice) j[s.name]["choices"] = s.choices;
    }
  }
  return j;
}

std::string ParamTable::help() const {
  std::string out;
  for (auto& s : specs_) {
    std::string left = "--" + s.name + (s.type == ParamType::Flag ? "" : " X");
    std::string dflt;
    if (s.type == ParamType::Flag) dflt = s.default_value.get<bool>() ? "on" : "off";
    else if (s.type == ParamType::Choice) dflt = s.default_value.get<std::string>().empty() ? "detect" : s.default_value.get<std::string>();
    else dflt = format_value(s, s.default_value.get<double>()) + (s.unit.empty() ? "" : " " + s.unit);
    char line[768];
    std::snprintf(line, sizeof line, "  %-24s %s (default %s; %s)\n", left.c_str(), s.doc.c_str(), dflt.c_str(),
                  range_text(s).c_str());
    out += line;
  }
  return out;
}

}  // namespace dg
