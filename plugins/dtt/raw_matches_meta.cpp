#include "raw_matches_meta.hpp"

#include "elements.hpp"

const DttSharedMeta<DttRawMatches>& dttRawMatchesMeta() {
  static const DttSharedMeta<DttRawMatches> meta("DttRawMatchesMetaAPI", "DttRawMatchesMeta");
  return meta;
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
