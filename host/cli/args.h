// A small command-line parser: flags, options with values, positional arguments and the
// parameter tables of the algorithms a subcommand runs. Every mistake is a dg::Error(Usage).
#pragma once
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "host/util/params.h"

namespace dg::cli {

class ArgParser {
 public:
  ArgParser(std::string command, std::string usage, std::string summary);
  void flag(const std::string& name, const std::string& doc);
  void option(const std::string& name, const std::string& metavar, const std::string& doc, std::string default_value = "");
  void params(ParamTable& table);
  void parse(const std::vector<std::string>& args);  // throws Usage; sets help_requested()

  bool help_requested() const { return help_; }
  std::string help() const;
  bool has(const std::string& name) const;  // flag given, or option given on the command line
  std::string get(const std::string& name) const;  // option value (or its default)
  std::optional<std::string> maybe(const std::string& name) const;
  int get_int(const std::string& name, int min, int max) const;
  double get_double(const std::string& name, double min, double max) const;
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  struct Opt {
    std::string name, metavar, doc, default_value;
    bool is_flag;
  };
  const Opt* find(const std::string& name) const;
  std::string command_, usage_, summary_;
  std::vector<Opt> opts_;
  std::vector<ParamTable*> tables_;
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
  bool help_ = false;
};

}  // namespace dg::cli
