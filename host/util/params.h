// Each algorithm declares its parameters once, in a static table of its Params struct (name,
// unit, valid range or choices, one-line doc, and the field), in the manner of Essentia's
// declareParameter. Defaults come from a default-constructed struct, never from the values a
// user set. Binding a table to an object gives a ParamTable, which drives option parsing and
// validation, --help, and the "parameters" object of every JSON report.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <variant>
#include <vector>

namespace dg {

enum class ParamType { Real, Integer, Flag, Choice };

// Value rules beyond the range, for ParamDecl::checks.
enum ParamCheck : unsigned {
  kPowerOfTwo = 1,   // an FFT length
  kEven = 2,         // a video dimension (4:2:0 chroma)
  kZeroAllowed = 4,  // 0 means "choose for me", besides [min, max]
};

// One declared parameter of struct P.
template <class P>
struct ParamDecl {
  const char* name;  // option name, without the leading dashes
  const char* unit;  // "s", "Hz", "frames", "" ...
  double min, max;   // Real and Integer
  std::variant<double P::*, int P::*, bool P::*, std::string P::*> field;
  const char* doc;   // one line; where a value needs reasoning, the line gives it
  std::vector<std::string> choices;  // Choice: the values allowed ("" for "detect")
  unsigned checks = 0;                    // ParamCheck bits
};

// A rule between two parameters of one struct: a below b, a at most b, or (flags) not both on.
struct ParamRule {
  enum Kind { Below, AtMost, Exclusive };
  const char* a;
  const char* b;
  Kind kind = Below;
};

struct ParamSpec {
  std::string name, unit, doc;
  ParamType type = ParamType::Real;
  double min = 0, max = 0;
  std::vector<std::string> choices;
  unsigned checks = 0;
  std::variant<double*, int*, bool*, std::string*> target;
  nlohmann::json default_value;
};

class ParamTable {
 public:
  explicit ParamTable(std::string group) : group_(std::move(group)) {}
  bool has(const std::string& name) const { return find(name) != nullptr; }
  const ParamSpec* find(const std::string& name) const;
  // Parses and checks one value; throws dg::Error(Usage) naming the parameter and what it takes.
  void set(const std::string& name, const std::string& value);
  nlohmann::json get(const std::string& name) const;
  // The cross-parameter rules and the per-value ones, on the bound object's current values;
  // throws dg::Error(Usage) naming the parameters.
  void validate() const;
  nlohmann::json to_json() const;  // {"name": {"value", "unit", "min", "max", "default"}} (+ "choices")
  std::string help() const;        // one line per parameter
  const std::string& group() const { return group_; }
  const std::vector<ParamSpec>& specs() const { return specs_; }

  template <class P>
  void add(const ParamDecl<P>& d, P& obj, const P& defaults);
  void add_rule(const ParamRule& r) { rules_.push_back(r); }

 private:
  void check_value(const ParamSpec& s) const;
  std::string group_;
  std::vector<ParamSpec> specs_;
  std::vector<ParamRule> rules_;
};

// GCC 12 inlines the visit's alternatives for member types P does not have (never taken: the
// variant holds one) and warns that they would read past P; the warning is about dead code.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
template <class P>
void ParamTable::add(const ParamDecl<P>& d, P& obj, const P& defaults) {
  ParamSpec s;
  s.name = d.name, s.unit = d.unit, s.doc = d.doc, s.min = d.min, s.max = d.max, s.choices = d.choices;
  s.checks = d.checks;
  std::visit(
      [&](auto member) {
        s.target = &(obj.*member);
        using T = std::decay_t<decltype(obj.*member)>;
        if constexpr (std::is_same_v<T, double>) s.type = ParamType::Real, s.default_value = defaults.*member;
        else if constexpr (std::is_same_v<T, int>) s.type = ParamType::Integer, s.default_value = double(defaults.*member);
        else if constexpr (std::is_same_v<T, bool>) s.type = ParamType::Flag, s.default_value = defaults.*member;
        else s.type = ParamType::Choice, s.default_value = defaults.*member;
      },
      d.field);
  specs_.push_back(std::move(s));
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

// The table of P (P::params() lists its declarations, P::param_rules() its rules) bound to obj.
template <class P>
ParamTable bind_params(const std::string& group, P& obj) {
  static const P defaults{};
  ParamTable t(group);
  for (const auto& d : P::params()) t.add(d, obj, defaults);
  if constexpr (requires { P::param_rules(); })
    for (const auto& r : P::param_rules()) t.add_rule(r);
  return t;
}
// Checks a struct's values against its table (domain code calls this before it runs).
template <class P>
void validate_params(const std::string& group, const P& obj) {
  P copy = obj;
  bind_params(group, copy).validate();
}

std::string format_number(double v);

}  // namespace dg
