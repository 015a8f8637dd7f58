#include "cli.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <unistd.h>

namespace dtt::cli {

Args::Args(int argc, char** argv, std::vector<std::string> value_flags, std::vector<std::string> bool_flags) {
  auto known = [](const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
  };
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.size() > 2 && a.compare(0, 2, "--") == 0) {
      std::string name = a.substr(2), value;
      const size_t eq = name.find('=');
      bool inline_value = eq != std::string::npos;
      if (inline_value) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
      }
      if (known(bool_flags, name)) {
        if (inline_value) { error_ = "--" + name + " takes no value"; return; }
        values_[name].push_back("1");
      } else if (known(value_flags, name)) {
        if (!inline_value) {
          if (i + 1 >= argc) { error_ = "--" + name + " needs a value"; return; }
          value = argv[++i];
        }
        values_[name].push_back(value);
      } else {
        error_ = "unknown option --" + name;
        return;
      }
    } else if (a == "-h") {
      values_["help"].push_back("1");
    } else {
      positional_.push_back(a);
    }
  }
}

std::string Args::get(const std::string& f, const std::string& def) const {
  auto it = values_.find(f);
  return it == values_.end() ? def : it->second.back();
}

const std::vector<std::string>& Args::all(const std::string& f) const {
  static const std::vector<std::string> none;
  auto it = values_.find(f);
  return it == values_.end() ? none : it->second;
}

namespace {

std::string compact(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace

double Args::number(const std::string& f, double def, double lo, double hi) {
  if (!has(f)) return def;
  const std::string s = get(f);
  try {
    size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size() || !std::isfinite(v)) throw 0;
    if (v < lo || v > hi) {
      error_ = "--" + f + " must be in " + compact(lo) + ".." + compact(hi) + " (got " + s + ")";
      return def;
    }
    return v;
  } catch (...) {
    error_ = "--" + f + " must be a number (got '" + s + "')";
    return def;
  }
}

int Args::integer(const std::string& f, int def, int lo, int hi) {
  if (!has(f)) return def;
  const std::string s = get(f);
  try {
    size_t used = 0;
    const long v = std::stol(s, &used);
    if (used != s.size()) throw 0;
    if (v < lo || v > hi) {
      error_ = "--" + f + " must be in " + std::to_string(lo) + ".." + std::to_string(hi) + " (got " + s + ")";
      return def;
    }
    return static_cast<int>(v);
  } catch (...) {
    error_ = "--" + f + " must be an integer (got '" + s + "')";
    return def;
  }
}

void Progress::operator()(int done, int total) {
  if (total <= 0) return;
  if (isatty(STDERR_FILENO)) {
    std::fprintf(stderr, "\r%s: %d/%d (%d%%)", what_.c_str(), done, total, 100 * done / total);
    std::fflush(stderr);
    last_decile_ = 0;
    return;
  }
  const int decile = 10 * done / total;
  if (decile != last_decile_) {
    std::fprintf(stderr, "%s: %d/%d (%d%%)\n", what_.c_str(), done, total, 100 * done / total);
    last_decile_ = decile;
  }
}

void Progress::finish(const std::string& summary) {
  if (isatty(STDERR_FILENO) && last_decile_ >= 0) std::fprintf(stderr, "\n");
  std::fprintf(stderr, "%s: %s\n", what_.c_str(), summary.c_str());
}

int usageError(const char* tool, const std::string& msg) {
  std::fprintf(stderr, "%s: %s\nTry '%s --help'.\n", tool, msg.c_str(), tool);
  return kUsage;
}

bool parseRange(const std::string& s, Range& out) {
  std::vector<float> v;
  size_t start = 0;
  while (start <= s.size()) {
    const size_t end = std::min(s.find(':', start), s.size());
    const std::string part = s.substr(start, end - start);
    try {
      size_t used = 0;
      v.push_back(std::stof(part, &used));
      if (used != part.size()) return false;
    } catch (...) {
      return false;
    }
    start = end + 1;
  }
  if (v.size() == 1) v = {v[0], v[0], 1};
  if (v.size() != 3 || !(v[2] > 0) || v[1] < v[0] || !std::isfinite(v[0]) || !std::isfinite(v[1])) return false;
  // A step so fine that the range holds more values than anyone trains on is a typo (0:360:1e-7
  // would ask for billions of templates): refuse it rather than run out of memory.
  if ((static_cast<double>(v[1]) - v[0]) / v[2] > kMaxRangeValues) return false;
  out = {v[0], v[1], v[2]};
  return true;
}

}  // namespace dtt::cli
