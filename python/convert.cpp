#include "convert.hpp"

#include <cerrno>
#include <cmath>
#include <sys/stat.h>

namespace gstdtt {

void valueError(const std::string& msg) { throw py::value_error(msg); }
void typeError(const std::string& msg) { throw py::type_error(msg); }

namespace {

std::string shapeText(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) {
    if (i) s += ", ";
    s += std::to_string(a.shape(i));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

std::string typeName(const py::handle& obj) { return py::str(py::type::handle_of(obj).attr("__name__")); }

}  // namespace

MatView toMat(const py::handle& obj, const ArraySpec& spec) {
  const std::string what = spec.what;
  if (!py::isinstance<py::array>(obj))
    typeError(what + " must be a numpy.ndarray of dtype uint8, got " + typeName(obj));
  MatView v;
  v.owner = py::reinterpret_borrow<py::array>(obj);
  const py::dtype dt = v.owner.dtype();
  const bool is_u8 = dt.kind() == 'u' && dt.itemsize() == 1;
  const bool is_bool = dt.kind() == 'b';
  if (!is_u8 && !(spec.allow_bool && is_bool))
    typeError(what + " must have dtype uint8" + std::string(spec.allow_bool ? " or bool" : "") + ", got " +
              py::repr(dt).cast<std::string>());
  const py::ssize_t nd = v.owner.ndim();
  const py::ssize_t channels = nd == 3 ? v.owner.shape(2) : 1;
  const bool ok_channels = (channels == 1 && spec.gray) || (channels == 3 && spec.bgr) || (channels == 4 && spec.bgra);
  if ((nd != 2 && nd != 3) || !ok_channels) {
    std::string shapes = spec.gray ? "HxW" : "";
    if (spec.gray) shapes += ", HxWx1";
    if (spec.bgr) shapes += std::string(shapes.empty() ? "" : ", ") + "HxWx3 (BGR)";
    if (spec.bgra) shapes += ", HxWx4 (BGRA)";
    valueError(what + " must have shape " + shapes + ", got shape " + shapeText(v.owner));
  }
  if (v.owner.size() == 0) valueError(what + " is empty (shape " + shapeText(v.owner) + ")");
  const py::ssize_t rows = v.owner.shape(0), cols = v.owner.shape(1);
  if (rows > INT32_MAX / 4 || cols > INT32_MAX / 4) valueError(what + " is too large (shape " + shapeText(v.owner) + ")");
  // Wrapped as it is when each row's pixels are packed and rows follow at a positive step; any
  // other layout (Fortran order, column steps, negative strides) is copied once.
  const bool packed = v.owner.strides(1) == channels && (nd == 2 || v.owner.strides(2) == 1) &&
                      v.owner.strides(0) >= cols * channels;
  if (!packed || is_bool) {
    py::module_ np = py::module_::import("numpy");
    py::object c = np.attr("ascontiguousarray")(v.owner);
    if (is_bool) c = c.attr("astype")(np.attr("uint8")).attr("__mul__")(255);
    v.owner = py::reinterpret_borrow<py::array>(c);
    v.copied = true;
  }
  const int type = CV_8UC(static_cast<int>(channels));
  // cv::Mat wants a non-const pointer; the engine only reads these images.
  void* data = const_cast<void*>(v.owner.data());
  v.mat = cv::Mat(static_cast<int>(rows), static_cast<int>(cols), type, data, static_cast<size_t>(v.owner.strides(0)));
  return v;
}

py::array fromMat(const cv::Mat& mat_in) {
  if (mat_in.depth() != CV_8U) throw std::invalid_argument("fromMat: only 8-bit images");
  // The array shares a heap copy of the header (the pixels themselves are not copied).
  auto* keep = new cv::Mat(mat_in.isContinuous() ? mat_in : mat_in.clone());
  py::capsule owner(keep, [](void* p) { delete static_cast<cv::Mat*>(p); });
  const py::ssize_t ch = keep->channels();
  std::vector<py::ssize_t> shape = {keep->rows, keep->cols};
  std::vector<py::ssize_t> strides = {static_cast<py::ssize_t>(keep->step[0]), ch};
  if (ch > 1) {
    shape.push_back(ch);
    strides.push_back(1);
  }
  return py::array(py::dtype::of<uint8_t>(), shape, strides, keep->data, owner);
}

py::object toPython(const nlohmann::json& j) {
  using t = nlohmann::json::value_t;
  switch (j.type()) {
    case t::null: return py::none();
    case t::boolean: return py::bool_(j.get<bool>());
    case t::number_integer: return py::int_(j.get<int64_t>());
    case t::number_unsigned: return py::int_(j.get<uint64_t>());
    case t::number_float: {
      const double d = j.get<double>();
      if (!std::isfinite(d)) return py::none();
      return py::float_(d);
    }
    case t::string: return py::str(j.get_ref<const std::string&>());
    case t::array: {
      py::list l;
      for (const auto& e : j) l.append(toPython(e));
      return std::move(l);
    }
    case t::object: {
      py::dict d;
      for (auto it = j.begin(); it != j.end(); ++it) d[py::str(it.key())] = toPython(it.value());
      return std::move(d);
    }
    case t::binary:
    case t::discarded: break;
  }
  return py::none();
}

nlohmann::json fromPython(const py::handle& obj, const char* what) {
  std::string text;
  try {
    text = py::str(py::module_::import("json").attr("dumps")(obj, py::arg("allow_nan") = false));
  } catch (py::error_already_set& e) {
    if (!e.matches(PyExc_TypeError) && !e.matches(PyExc_ValueError)) throw;
    typeError(std::string(what) + " must be JSON-like (dicts, lists, str, numbers, bool, None): " + e.what());
  }
  return nlohmann::json::parse(text);
}

std::string pathArg(const py::handle& obj, const char* what) {
  if (py::isinstance<py::str>(obj)) return obj.cast<std::string>();
  if (py::hasattr(obj, "__fspath__")) {
    py::object p = obj.attr("__fspath__")();
    if (py::isinstance<py::str>(p)) return p.cast<std::string>();
    if (py::isinstance<py::bytes>(p)) return p.cast<std::string>();
  }
  if (py::isinstance<py::bytes>(obj)) return obj.cast<std::string>();
  typeError(std::string(what) + " must be a path (str or os.PathLike), got " + typeName(obj));
}

void requireExists(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0) return;
  const int err = errno;
  if (err != ENOENT && err != ENOTDIR) return;  // the engine's reader names the problem
  errno = err;
  PyErr_SetFromErrnoWithFilename(PyExc_FileNotFoundError, path.c_str());
  throw py::error_already_set();
}

dtt::Range rangeArg(const py::handle& obj, const char* what, bool need_step) {
  const std::string w = what;
  std::vector<double> v;
  if (py::isinstance<py::float_>(obj) || py::isinstance<py::int_>(obj)) {
    v = {obj.cast<double>()};
  } else if (py::isinstance<py::sequence>(obj) && !py::isinstance<py::str>(obj)) {
    for (const py::handle& e : obj.cast<py::sequence>()) {
      if (!py::isinstance<py::float_>(e) && !py::isinstance<py::int_>(e))
        typeError(w + " must hold numbers, got " + typeName(e));
      v.push_back(e.cast<double>());
    }
  } else {
    typeError(w + " must be a number or a (min, max" + std::string(need_step ? ", step" : "") + ") tuple, got " +
              typeName(obj));
  }
  if (v.size() == 1) v = {v[0], v[0], 1};
  if (!need_step && v.size() == 2) v.push_back(1);
  const std::string form = need_step ? "(min, max, step)" : "(min, max)";
  if (v.size() != 3) valueError(w + " must be " + form + ", got " + std::to_string(v.size()) + " numbers");
  if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !(v[2] > 0) || !std::isfinite(v[2]))
    valueError(w + " must be finite with step > 0");
  if (v[1] < v[0]) valueError(w + " must have min <= max");
  if ((v[1] - v[0]) / v[2] > 100000) valueError(w + ": the step is so fine that the range holds over 100000 values");
  return dtt::Range{static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])};
}

}  // namespace gstdtt
