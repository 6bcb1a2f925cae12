// Errors thrown by every cad2skill library. Libraries throw; only main() and tests catch.
#pragma once

#include <stdexcept>
#include <string>

namespace cad2skill {

// Bad input: a file, a config value or data that cannot be used. The message says what failed,
// where, and the offending value. main() maps it to exit code 1.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Bad command-line usage. main() maps it to exit code 2.
class UsageError : public Error {
 public:
  explicit UsageError(const std::string& message) : Error(message) {}
};

}  // namespace cad2skill
