#include "raw_matches_meta.hpp"

#include "elements.hpp"

#include <gst/video/video.h>

#include <new>

namespace {

gboolean metaInit(GstMeta* meta, gpointer, GstBuffer*) {
  auto* m = reinterpret_cast<DttRawMatchesMeta*>(meta);
  new (&m->model) std::shared_ptr<const dtt::Model>();
  new (&m->matches) std::vector<dtt::Match>();
  m->width = m->height = 0;
  return TRUE;
}

void metaFree(GstMeta* meta, GstBuffer*) {
  using Ptr = std::shared_ptr<const dtt::Model>;
  using Vec = std::vector<dtt::Match>;
  auto* m = reinterpret_cast<DttRawMatchesMeta*>(meta);
  m->model.~Ptr();
  m->matches.~Vec();
}

// Kept on whole-buffer copies; dropped on any other transform (the boxes would not fit).
gboolean metaTransform(GstBuffer* dest, GstMeta* meta, GstBuffer*, GQuark type, gpointer data) {
  if (!GST_META_TRANSFORM_IS_COPY(type) || static_cast<GstMetaTransformCopy*>(data)->region) return TRUE;
  const auto* m = reinterpret_cast<DttRawMatchesMeta*>(meta);
  dttAttachRawMatches(dest, m->model, m->matches, m->width, m->height);
  return TRUE;
}

const GstMetaInfo* metaInfo() {
  static const GstMetaInfo* info = nullptr;
  if (g_once_init_enter(&info)) {
    const GstMetaInfo* i = gst_meta_register(dtt_raw_matches_meta_api_get_type(), "DttRawMatchesMeta",
                                             sizeof(DttRawMatchesMeta), metaInit, metaFree, metaTransform);
    g_once_init_leave(&info, i);
  }
  return info;
}

}  // namespace

GType dtt_raw_matches_meta_api_get_type() {
  static GType type = 0;
  static const gchar* tags[] = {GST_META_TAG_VIDEO_STR, nullptr};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, gst_meta_api_type_register("DttRawMatchesMetaAPI", tags));
  return type;
}

void dttAttachRawMatches(GstBuffer* buffer, std::shared_ptr<const dtt::Model> model, std::vector<dtt::Match> matches,
                         guint width, guint height) {
  auto* m = reinterpret_cast<DttRawMatchesMeta*>(gst_buffer_add_meta(buffer, metaInfo(), nullptr));
  if (!m) return;
  m->model = std::move(model);
  m->matches = std::move(matches);
  m->width = width;
  m->height = height;
}

DttRawMatchesMeta* dttFindRawMatches(GstBuffer* buffer) {
  return reinterpret_cast<DttRawMatchesMeta*>(gst_buffer_get_meta(buffer, dtt_raw_matches_meta_api_get_type()));
}

bool dttPeerTakesRawMatches(GstPad* pad) {
  GstPad* peer = gst_pad_get_peer(pad);
  if (!peer) return false;
  GstObject* parent = gst_pad_get_parent(peer);
  const bool nms = parent && G_TYPE_CHECK_INSTANCE_TYPE(parent, gst_dtt_nms_get_type());
  if (parent) gst_object_unref(parent);
  gst_object_unref(peer);
  return nms;
}
