// Small helpers for reading JSON files with errors that name the file, line and field.
#pragma once

#include "dtt/eval.hpp"

#include <nlohmann/json.hpp>

#include <string>

// Internal to libgst-dtt-1.0: hidden, so the shared library does not export it.
#pragma GCC visibility push(hidden)
namespace dtt::eval::detail {

std::string readFile(const std::string& path);
// Parses a whole JSON document; a syntax error names the line (and column) it was found on.
nlohmann::json parseJsonFile(const std::string& path);
// 1-based line of a byte offset in text.
int lineOfOffset(const std::string& text, size_t offset);

// `where` names the place (e.g. "scene_gt.json: image \"3\", instance 2") for the error message.
const nlohmann::json& field(const nlohmann::json& obj, const char* name, const std::string& where);
double number(const nlohmann::json& v, const std::string& what, const std::string& where);
cv::Rect2d boxField(const nlohmann::json& obj, const char* name, const std::string& where);
// n numbers from an array field.
std::vector<double> numbers(const nlohmann::json& obj, const char* name, size_t n, const std::string& where);
Pose poseFromRt(const std::vector<double>& R, const std::vector<double>& t);

}  // namespace dtt::eval::detail
#pragma GCC visibility pop
