// Each algorithm declares its parameters once (name, unit, valid range, default, one-line doc)
// by binding them to the fields of its Params struct. The table drives option parsing and
// validation, --help, and the "parameters" object of every JSON report.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <variant>
#include <vector>

namespace dg {

struct ParamSpec {
  std::string name;   // option name, without the leading dashes
  std::string unit;   // "s", "Hz", "frames", "" ...
  double min = 0, max = 0;
  std::string doc;
  std::variant<double*, int*> target;
  double default_value = 0;
};

class ParamTable {
 public:
  explicit ParamTable(std::string group) : group_(std::move(group)) {}
  void add(const std::string& name, const std::string& unit, double min, double max, double* field, const std::string& doc);
  void add(const std::string& name, const std::string& unit, int min, int max, int* field, const std::string& doc);
  bool has(const std::string& name) const;
  // Parses and range-checks; throws dg::Error(Usage) naming the option and its valid range.
  void set(const std::string& name, const std::string& value);
  double get(const std::string& name) const;
  nlohmann::json to_json() const;
  std::string help() const;  // one line per parameter
  const std::string& group() const { return group_; }
  const std::vector<ParamSpec>& specs() const { return specs_; }

 private:
  std::string group_;
  std::vector<ParamSpec> specs_;
};

std::string format_number(double v);

}  // namespace dg
