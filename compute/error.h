// Errors that reach the user. Raised where a problem is detected, reported once by the
// command line, which maps each kind to a documented exit code (see README "Exit codes").
#pragma once
#include <stdexcept>
#include <string>

namespace dg {

enum class ErrorKind {
  Input = 1,    // a bad or unreadable input file (the message names the file and where)
  Usage = 2,    // unknown subcommand or option, value out of range
  Device = 3,   // no usable Vulkan device / Vulkan failure
  Output = 4,   // an output could not be written
  Interrupted = 130,
};

class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const { return kind_; }
  int exit_code() const { return static_cast<int>(kind_); }

 private:
  ErrorKind kind_;
};

inline Error input_error(const std::string& m) { return Error(ErrorKind::Input, m); }
inline Error usage_error(const std::string& m) { return Error(ErrorKind::Usage, m); }
inline Error device_error(const std::string& m) { return Error(ErrorKind::Device, m); }
inline Error output_error(const std::string& m) { return Error(ErrorKind::Output, m); }

}  // namespace dg
