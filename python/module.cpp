// The gstdtt Python module: gst-dtt's engine (models, training, detection, evaluation) on numpy
// arrays. The parts live in model.cpp and evaluate.cpp; conversions in convert.cpp.
#include "bindings.hpp"
#include "convert.hpp"

#include "dtt/camera_io.hpp"
#include "dtt/model.hpp"
#include "dtt/rank.hpp"
#include "dtt/eval.hpp"
#ifdef DTT_HAVE_RENDER
#include "dtt/mesh.hpp"
#endif

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>

#ifndef DTT_VERSION
#error "DTT_VERSION must be defined (python/meson.build passes the project version)"
#endif

namespace py = pybind11;

namespace {

// gstdtt.imread: the decoding the tools use, so that detect() sees what dtt-detect sees.
py::array imread(const py::handle& path_obj, const std::string& mode) {
  const std::string path = gstdtt::pathArg(path_obj, "path");
  int flags = cv::IMREAD_COLOR;
  if (mode == "gray") flags = cv::IMREAD_GRAYSCALE;
  else if (mode == "unchanged") flags = cv::IMREAD_UNCHANGED;
  else if (mode != "color") gstdtt::valueError("mode must be 'color', 'gray' or 'unchanged'");
  gstdtt::requireExists(path);
  cv::Mat img;
  {
    py::gil_scoped_release nogil;
    img = cv::imread(path, flags);
    // As dtt-train: deeper images scaled to 8 bits.
    if (!img.empty() && img.depth() != CV_8U) img.convertTo(img, CV_8U, img.depth() == CV_16U ? 1.0 / 256 : 1.0);
  }
  if (img.empty()) gstdtt::valueError(path + ": cannot read the image (not an image, or a format OpenCV cannot decode)");
  return gstdtt::fromMat(img);
}

}  // namespace

PYBIND11_MODULE(gstdtt, m) {
  // The errors come back as exceptions naming the file; OpenCV's own warnings would repeat them.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  m.doc() = R"doc(
gst-dtt's engine in Python: real-time detection of specific objects with gradient-orientation
templates (LINE-2D, DTT).

    import gstdtt
    model = gstdtt.Model()
    model.train_image(image, mask, name="part", rotations=(-180, 180, 5))   # numpy uint8
    model.save("parts.dtt")
    for d in gstdtt.Model.load("parts.dtt").detect(frame, threshold=80):
        print(d["object"], d["score"], d["box"])
    summary = gstdtt.evaluate("gt.json", [{"image": "a.png", "detections": dets}])

detect() gives the records dtt-detect writes, with its options and defaults; evaluate() scores
them as dtt-eval does. Errors: ValueError / TypeError for bad arguments, FileNotFoundError for a
missing file, and gstdtt.Error's subclasses (ModelError, CameraError, MeshError, EvalError,
RankerError) naming the file and the problem.
)doc";
  m.attr("__version__") = DTT_VERSION;
#ifdef DTT_HAVE_RENDER
  m.attr("HAVE_MESH") = true;
#else
  m.attr("HAVE_MESH") = false;
#endif

  static py::handle base_error = PyErr_NewExceptionWithDoc(
      "gstdtt.Error", "Base of gstdtt's errors: the message names the file and what is wrong with it.",
      PyExc_RuntimeError, nullptr);
  if (!base_error) throw py::error_already_set();
  m.attr("Error") = base_error;
  py::register_exception<dtt::ModelError>(m, "ModelError", base_error)
      .doc() = "A model file or model that cannot be read or written (missing, truncated, corrupt, inconsistent).";
  py::register_exception<dtt::CameraError>(m, "CameraError", base_error)
      .doc() = "A camera intrinsics file or dict that cannot be read.";
  py::register_exception<dtt::eval::EvalError>(m, "EvalError", base_error)
      .doc() = "Ground truth or detections that cannot be read (the message names the file and the line or field).";
  py::register_exception<dtt::RankerError>(m, "RankerError", base_error)
      .doc() = "A ranking network that cannot be loaded.";
#ifdef DTT_HAVE_RENDER
  py::register_exception<dtt::MeshError>(m, "MeshError", base_error)
      .doc() = "A mesh file that cannot be read (missing, unreadable, no triangles).";
#else
  {
    py::handle mesh_error = PyErr_NewExceptionWithDoc("gstdtt.MeshError", "A mesh file that cannot be read.",
                                                      base_error.ptr(), nullptr);
    if (!mesh_error) throw py::error_already_set();
    m.attr("MeshError") = mesh_error;
  }
#endif

  m.def("imread", &imread, py::arg("path"), py::arg("mode") = "color", R"doc(
imread(path, mode='color') -> numpy.ndarray (uint8)

Reads an image file as the tools do: 'color' gives HxWx3 BGR (dtt-detect's reading), 'gray'
HxW, 'unchanged' the file's channels (BGRA with alpha; dtt-train's reading), 16-bit images
scaled to 8 bits. Raises FileNotFoundError or ValueError naming the file.
)doc");
  m.def(
      "_array_info",
      [](const py::handle& a) {
        gstdtt::ArraySpec spec;
        spec.bgra = true;
        spec.allow_bool = true;
        const gstdtt::MatView v = gstdtt::toMat(a, spec);
        py::dict d;
        d["data"] = reinterpret_cast<uintptr_t>(v.mat.data);
        d["copied"] = v.copied;
        d["step"] = v.mat.step[0];
        return d;
      },
      py::arg("array"),
      "Internal, for tests: how the module sees an array ({'data': address of the pixels it reads, "
      "'copied': whether it had to copy them, 'step': bytes per row}).");

  gstdtt::defineModel(m);
  gstdtt::defineEvaluate(m);
}
