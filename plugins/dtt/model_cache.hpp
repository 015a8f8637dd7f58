// Loaded models shared between elements: dttgradient, dttmatch and dttoverlay naming the same
// file get the same immutable Model, loaded once.
#pragma once

#include "dtt/model.hpp"

#include <memory>
#include <string>

// Loads `path` (or returns the copy already loaded, when the file has not changed since).
// Throws dtt::ModelError naming the file and the reason.
std::shared_ptr<const dtt::Model> dttLoadModelShared(const std::string& path);
