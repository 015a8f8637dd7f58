// The parts of the gstdtt module, each defined in its own file.
#pragma once

#include <pybind11/pybind11.h>

namespace gstdtt {

// gstdtt.Model, gstdtt.Ranker (model.cpp).
void defineModel(pybind11::module_& m);
// gstdtt.evaluate (evaluate.cpp).
void defineEvaluate(pybind11::module_& m);

}  // namespace gstdtt
