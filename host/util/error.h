// Errors that reach the user. Raised where a problem is detected, reported once by the command
// line, which maps each kind to a documented exit code (see README "Exit codes").
#pragma once
#include <cstdio>
#include <stdexcept>
#include <string>

namespace dg {

enum class ErrorKind {
  Input = 1,     // a bad or unreadable input file (the message names the file and where)
  Usage = 2,     // unknown subcommand or option, a parameter out of range
  Device = 3,    // no usable Vulkan device / Vulkan failure
  Output = 4,    // an output could not be written
  Internal = 70, // a broken internal contract (a kernel called with inconsistent inputs): a bug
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

// Where in an input a problem is: a file and line (BVH, JSON), a file and time (audio), or the
// file alone.
struct Location {
  std::string file;
  int line = 0;       // 1-based; 0: none
  double time = -1;   // seconds; < 0: none
  std::string str() const {
    if (line > 0) return file + ":" + std::to_string(line);
    if (time >= 0) {
      char t[32];
      std::snprintf(t, sizeof t, "%.3f s", time);
      return file + " at " + t;
    }
    return file;
  }
};

inline Error input_error(const std::string& m) { return Error(ErrorKind::Input, m); }
inline Error input_error(const Location& where, const std::string& m) { return Error(ErrorKind::Input, where.str() + ": " + m); }
inline Error usage_error(const std::string& m) { return Error(ErrorKind::Usage, m); }
inline Error device_error(const std::string& m) { return Error(ErrorKind::Device, m); }
inline Error output_error(const std::string& m) { return Error(ErrorKind::Output, m); }
inline Error internal_error(const std::string& m) { return Error(ErrorKind::Internal, m); }

}  // namespace dg
