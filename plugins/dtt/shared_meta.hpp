// A buffer meta that holds a shared_ptr<const T> to something computed from the frame (its
// feature pyramid, dttmatch's raw matches), so that copies of the buffer share it instead of
// computing it again. Kept on whole-buffer copies (the same pixels); dropped on scaling and any
// other transform, since it describes these pixels.
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

#include <memory>
#include <new>

template <class T>
class DttSharedMeta {
 public:
  // One meta API per T, registered on first use under `api_name` ("...API") and `impl_name`.
  // By default it describes the pixels themselves (tagged so that any colour, size or orientation
  // change drops it); `geometry_only` values (regions) survive colour conversion.
  DttSharedMeta(const char* api_name, const char* impl_name, bool geometry_only = false) {
    static const gchar* pixel_tags[] = {GST_META_TAG_VIDEO_STR, GST_META_TAG_VIDEO_SIZE_STR,
                                        GST_META_TAG_VIDEO_ORIENTATION_STR, GST_META_TAG_VIDEO_COLORSPACE_STR, nullptr};
    static const gchar* geometry_tags[] = {GST_META_TAG_VIDEO_STR, GST_META_TAG_VIDEO_SIZE_STR,
                                           GST_META_TAG_VIDEO_ORIENTATION_STR, nullptr};
    api_ = gst_meta_api_type_register(api_name, geometry_only ? geometry_tags : pixel_tags);
    info_ = gst_meta_register(api_, impl_name, sizeof(Meta), init, release, transform);
  }
  GType api() const { return api_; }

  // Attaches `value` to a writable buffer.
  void attach(GstBuffer* buffer, std::shared_ptr<const T> value) const {
    if (auto* m = reinterpret_cast<Meta*>(gst_buffer_add_meta(buffer, info_, nullptr))) m->value = std::move(value);
  }
  // Each value attached to `buffer` in turn, until `fn` returns true; that value, or null.
  template <class F>
  std::shared_ptr<const T> find(GstBuffer* buffer, F&& fn) const {
    gpointer state = nullptr;
    while (GstMeta* m = gst_buffer_iterate_meta_filtered(buffer, &state, api_))
      if (const auto& v = reinterpret_cast<Meta*>(m)->value; v && fn(*v)) return v;
    return nullptr;
  }
  // Removes every value of this kind from a writable buffer.
  void remove(GstBuffer* buffer) const {
    while (GstMeta* m = gst_buffer_get_meta(buffer, api_)) gst_buffer_remove_meta(buffer, m);
  }

 private:
  struct Meta {
    GstMeta meta;
    std::shared_ptr<const T> value;
  };
  static gboolean init(GstMeta* meta, gpointer, GstBuffer*) {
    new (&reinterpret_cast<Meta*>(meta)->value) std::shared_ptr<const T>();
    return TRUE;
  }
  static void release(GstMeta* meta, GstBuffer*) {
    using Ptr = std::shared_ptr<const T>;
    reinterpret_cast<Meta*>(meta)->value.~Ptr();
  }
  static gboolean transform(GstBuffer* dest, GstMeta* meta, GstBuffer*, GQuark type, gpointer data) {
    if (GST_META_TRANSFORM_IS_COPY(type) && !static_cast<GstMetaTransformCopy*>(data)->region) {
      const GstMetaInfo* info = meta->info;
      if (auto* m = reinterpret_cast<Meta*>(gst_buffer_add_meta(dest, info, nullptr)))
        m->value = reinterpret_cast<Meta*>(meta)->value;
    }
    return TRUE;  // anything else: dropped on purpose
  }
  GType api_;
  const GstMetaInfo* info_;
};
