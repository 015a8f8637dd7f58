// Small command-line helpers shared by the tools: flag parsing, exit codes, progress lines.
#pragma once

#include "dtt/train.hpp"

#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace dtt::cli {

constexpr int kOk = 0;
constexpr int kFailure = 1;
constexpr int kUsage = 2;

// Parses "--flag value", "--flag=value" and boolean "--flag". Unknown flags are an error.
class Args {
 public:
  Args(int argc, char** argv, std::vector<std::string> value_flags, std::vector<std::string> bool_flags);
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  bool has(const std::string& f) const { return values_.count(f) > 0; }
  std::string get(const std::string& f, const std::string& def = "") const;
  const std::vector<std::string>& all(const std::string& f) const;  // repeated flags
  const std::vector<std::string>& positional() const { return positional_; }
  // Typed getters: on bad text they record an error and return the default.
  double number(const std::string& f, double def, double lo, double hi);
  int integer(const std::string& f, int def, int lo, int hi);

 private:
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positional_;
  std::string error_;
};

// A progress line on stderr that rewrites itself on a terminal and prints every ~10% otherwise.
class Progress {
 public:
  explicit Progress(std::string what) : what_(std::move(what)) {}
  void operator()(int done, int total);
  void finish(const std::string& summary);

 private:
  std::string what_;
  int last_decile_ = -1;
};

int usageError(const char* tool, const std::string& msg);

// Parses "MIN:MAX:STEP" (or a single value) into `out`; false on bad text, MAX < MIN, STEP <= 0 or
// more than kMaxRangeValues steps, leaving `out` untouched.
constexpr double kMaxRangeValues = 100000;
bool parseRange(const std::string& s, Range& out);

}  // namespace dtt::cli
