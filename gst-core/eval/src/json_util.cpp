#include "json_util.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

namespace dtt::eval::detail {

std::string readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw EvalError(path + ": cannot open file");
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw EvalError(path + ": read error");
  return ss.str();
}

int lineOfOffset(const std::string& text, size_t offset) {
  if (offset > text.size()) offset = text.size();
  int line = 1;
  for (size_t i = 0; i < offset; ++i)
    if (text[i] == '\n') ++line;
  return line;
}

nlohmann::json parseJsonFile(const std::string& path) {
  const std::string text = readFile(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is 1-based and points just past the offending character.
    const size_t at = e.byte > 0 ? e.byte - 1 : 0;
    throw EvalError(path + ":" + std::to_string(lineOfOffset(text, at)) + ": invalid JSON (" + e.what() + ")");
  } catch (const nlohmann::json::exception& e) {  // out_of_range.406: a number beyond double's range
    throw EvalError(path + ": invalid JSON (" + e.what() + ")");
  }
}

const nlohmann::json& field(const nlohmann::json& obj, const char* name, const std::string& where) {
  if (!obj.is_object()) throw EvalError(where + ": expected a JSON object");
  auto it = obj.find(name);
  if (it == obj.end()) throw EvalError(where + ": missing field \"" + name + "\"");
  return *it;
}

double number(const nlohmann::json& v, const std::string& what, const std::string& where) {
  if (!v.is_number()) throw EvalError(where + ": \"" + what + "\" must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw EvalError(where + ": \"" + what + "\" must be finite");
  return d;
}

std::vector<double> numbers(const nlohmann::json& obj, const char* name, size_t n, const std::string& where) {
  const auto& a = field(obj, name, where);
  if (!a.is_array() || a.size() != n)
    throw EvalError(where + ": \"" + name + "\" must be an array of " + std::to_string(n) + " numbers");
  std::vector<double> out;
  out.reserve(n);
  for (const auto& v : a) out.push_back(number(v, name, where));
  return out;
}

cv::Rect2d boxField(const nlohmann::json& obj, const char* name, const std::string& where) {
  const auto b = numbers(obj, name, 4, where);
  return {b[0], b[1], b[2], b[3]};
}

Pose poseFromRt(const std::vector<double>& R, const std::vector<double>& t) {
  Pose p;
  for (int i = 0; i < 9; ++i) p.R.val[i] = R[i];
  for (int i = 0; i < 3; ++i) p.t[i] = t[i];
  p.valid = true;
  return p;
}

}  // namespace dtt::eval::detail
