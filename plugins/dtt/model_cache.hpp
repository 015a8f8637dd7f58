// Loaded models shared between elements: dttgradient, dttmatch and dttoverlay naming the same
// file get the same immutable Model, loaded once. And the ranking network of dttrank and dttverify.
#pragma once

#include "dtt/model.hpp"
#include "dtt/rank.hpp"

#include <gst/gst.h>

#include <memory>
#include <string>

// Loads `path` (or returns the copy already loaded, when the file has not changed since).
// Throws dtt::ModelError naming the file and the reason.
std::shared_ptr<const dtt::Model> dttLoadModelShared(const std::string& path);

// The ranker descriptor `path` and its network, loaded at READY->PAUSED; null after posting an
// element error on `element` that names the file (or says that none was given).
std::shared_ptr<dtt::Ranker> dttLoadRanker(GstElement* element, const std::string& path);
