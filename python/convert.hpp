// Conversions between Python and the engine: numpy arrays as cv::Mat (without copying where the
// layout allows), nlohmann::json as Python objects, paths, and checks that raise Python errors.
#pragma once

#include "dtt/train.hpp"
#include "dtt/types.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

namespace gstdtt {

namespace py = pybind11;

// An array seen as a cv::Mat. `mat` points into `owner`'s buffer: `owner` is the caller's array
// when its rows are packed (C-contiguous, or a row/column crop of such an array), else a
// C-contiguous copy made here (`copied`). Keep the view alive while `mat` is used.
struct MatView {
  cv::Mat mat;
  py::array owner;
  bool copied = false;
};

// What an array may hold: which channel counts (1 = HxW or HxWx1) and whether bool is accepted
// (masks: True = object, stored as 255).
struct ArraySpec {
  const char* what = "image";  // the argument's name in messages
  bool gray = true, bgr = true, bgra = false;
  bool allow_bool = false;
};

// Raises TypeError (not a numpy array, dtype not uint8) or ValueError (shape, empty).
MatView toMat(const py::handle& obj, const ArraySpec& spec);

// A numpy array owning (sharing) the Mat's data, HxW or HxWxC uint8.
py::array fromMat(const cv::Mat& mat);

// JSON to Python: dicts, lists, str, int, float, bool, None. Non-finite numbers become None, as
// nlohmann::json::dump writes them (null), so the objects equal the parsed JSON text.
py::object toPython(const nlohmann::json& j);
// Python to JSON through the json module (dicts, lists, numbers, str, bool, None).
nlohmann::json fromPython(const py::handle& obj, const char* what);

// A str or os.PathLike as a path string; TypeError otherwise.
std::string pathArg(const py::handle& obj, const char* what);
// Raises FileNotFoundError (errno ENOENT, with the file name) when `path` does not exist.
void requireExists(const std::string& path);

// "MIN:MAX:STEP" ranges from a number (one value) or a (min, max, step) / (min, max) sequence,
// checked as the tools check them; ValueError naming `what` otherwise.
dtt::Range rangeArg(const py::handle& obj, const char* what, bool need_step);

// Raises ValueError with `msg` (helper for the argument checks).
[[noreturn]] void valueError(const std::string& msg);
[[noreturn]] void typeError(const std::string& msg);

}  // namespace gstdtt
