// A small command-line parser: flags, options with values (paths, names), positional arguments,
// and the parameter tables of the algorithms a subcommand runs, which own every numeric, choice
// and on/off setting with its range. Every mistake is a dg::Error(Usage).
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
  // An option with a value. A one-letter name is written -x, a longer one --name.
  void option(const std::string& name, const std::string& metavar, const std::string& doc);
  void params(ParamTable table);  // the table's object must outlive the parser
  void parse(const std::vector<std::string>& args);  // throws Usage; sets help_requested()

  bool help_requested() const { return help_; }
  std::string help() const;
  bool has(const std::string& name) const;  // flag or option given on the command line
  std::string get(const std::string& name) const;  // option value, or "" when not given
  std::optional<std::string> maybe(const std::string& name) const;
  bool given(const std::string& param) const;  // a table parameter set on the command line
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  struct Opt {
    std::string name, metavar, doc;
    bool is_flag;
  };
  const Opt* find(const std::string& name) const;
  ParamTable* table_of(const std::string& name);
  std::string command_, usage_, summary_;
  std::vector<Opt> opts_;
  std::vector<ParamTable> tables_;
  std::map<std::string, std::string> values_;
  std::vector<std::string> given_params_;
  std::vector<std::string> positional_;
  bool help_ = false;
};

std::string option_spelling(const std::string& name);  // "-o" or "--name"

}  // namespace dg::cli
