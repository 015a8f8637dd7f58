/* Object rankings on GStreamer buffers: which objects are likely in a region of the frame (or in
 * the whole frame), best first, with scores. A ranker (an application's classifier today, dttrank
 * later) writes them; dttmatch search=first-match tries the objects in that order.
 *
 * Each ranking is a GstCustomMeta named DTT_RANKING_META ("DttRankingMeta") holding a
 * "dtt-ranking" structure: x, y, width, height (G_TYPE_INT; all 0 for the whole frame), and
 * "objects" and "scores", GstValueArrays of strings and doubles of the same length. Plain C. */
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

G_BEGIN_DECLS

#define DTT_RANKING_META "DttRankingMeta"
#define DTT_RANKING_STRUCTURE "dtt-ranking"

/* Registers the meta (once; every other call does it too). */
void dtt_ranking_meta_register (void);

/* Attaches a ranking of `n` objects (names, best first, and their scores) to a writable buffer,
 * for `region` or, when it is NULL, the whole frame. FALSE when the buffer is not writable or an
 * argument is NULL while n > 0. */
gboolean dtt_buffer_add_ranking (GstBuffer *buffer, const GstVideoRectangle *region, const gchar *const *objects,
                                 const gdouble *scores, guint n);

/* Number of rankings on `buffer`. */
guint dtt_buffer_get_ranking_count (GstBuffer *buffer);

/* Ranking `index` (0-based, in the order they were attached): returns its number of objects and
 * writes the first `max` names (valid while the buffer lives) and scores; either may be NULL.
 * `region` (may be NULL) gets its region, and `whole_frame` (may be NULL) whether it has none.
 * 0 when there is no such ranking. */
guint dtt_buffer_get_ranking (GstBuffer *buffer, guint index, GstVideoRectangle *region, gboolean *whole_frame,
                              const gchar **objects, gdouble *scores, guint max);

G_END_DECLS
