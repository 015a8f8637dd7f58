// The dtt plugin: LINE-2D / DTT gradient-template detection elements.
#include "elements.hpp"
#include "pyramid_meta.hpp"
#include "learn_meta.hpp"
#include "raw_matches_meta.hpp"

#ifndef PACKAGE
#define PACKAGE "gst-dtt"
#endif
// The project has no public home page yet: GStreamer's own wording for a plugin without one.
#define GST_DTT_ORIGIN "Unknown package origin"

static gboolean plugin_init(GstPlugin* plugin) {
  dttPyramidMeta();  // registers the meta API before any element uses it
  dttRawMatchesMeta();
  dttLearnMeta();
  gboolean ok = TRUE;
  ok &= GST_ELEMENT_REGISTER(dttgradient, plugin);
  ok &= GST_ELEMENT_REGISTER(dttmatch, plugin);
  ok &= GST_ELEMENT_REGISTER(dttnms, plugin);
  ok &= GST_ELEMENT_REGISTER(dttoverlay, plugin);
  ok &= GST_ELEMENT_REGISTER(dttjson, plugin);
  ok &= GST_ELEMENT_REGISTER(dttlearn, plugin);
  ok &= GST_ELEMENT_REGISTER(dttrank, plugin);
  ok &= GST_ELEMENT_REGISTER(dttverify, plugin);
#ifdef DTT_HAVE_PUBLISH
  ok &= GST_ELEMENT_REGISTER(dttpublish, plugin);
#endif
  ok &= GST_ELEMENT_REGISTER(dttdetect, plugin);  // last: it copies the others' properties
  return ok;
}

GST_PLUGIN_DEFINE(GST_VERSION_MAJOR, GST_VERSION_MINOR, dtt,
                  "Real-time object detection with gradient-orientation templates (LINE-2D, DTT)", plugin_init,
                  DTT_VERSION, "LGPL", "gst-dtt", GST_DTT_ORIGIN)
