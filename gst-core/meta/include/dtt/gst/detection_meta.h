/* Reading and writing dtt detections on GStreamer buffers.
 *
 * Each detection is a GstVideoRegionOfInterestMeta whose roi_type is the object name. Its params
 * hold a "detection" structure in DL Streamer's layout (label, label_id, confidence 0..1,
 * normalized x_min/y_min/x_max/y_max) and a "dtt" structure with the matcher's details
 * (template-id, score in percent, rotation, scale, view-id, the unclipped box and, when known,
 * the 6D pose). Plain C so that C apps can use it too. */
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

G_BEGIN_DECLS

#define DTT_DETECTION_STRUCTURE "detection"
#define DTT_DTT_STRUCTURE "dtt"

typedef struct {
  const gchar *object;      /* the ROI's roi_type; valid while the buffer lives */
  gint object_id;           /* index in the model, -1 when unknown */
  gdouble score;            /* percent, 0..100 */
  gdouble confidence;       /* score / 100 */
  gint x, y, width, height; /* box in pixels; may reach over the frame border */
  gint template_id;         /* -1 when the ROI did not come from dttmatch */
  gint view_id;
  gdouble rotation;         /* degrees */
  gdouble scale;
  gint origin_x, origin_y;  /* where the template's level-0 origin sits, pixels */
  gboolean has_pose;
  gdouble R[9];             /* row-major rotation, camera frame */
  gdouble t[3];             /* translation, millimetres */
  gboolean from_dtt;        /* TRUE when the ROI carries the "dtt" structure */
  GstVideoRegionOfInterestMeta *meta;
  gboolean has_rbox;
  gdouble rbox[5];          /* rotated box: centre x, y, width, height, angle (degrees, clockwise
                             * on screen as cv::RotatedRect; image-learnt parts) */
  gboolean placed;          /* placement_x/y hold where the part's shape origin lies (sub-pixel);
                             * with rotation and scale they are the part's 2D pose */
  gdouble placement_x, placement_y;
  gboolean refined;         /* the pose comes from refinement (dttmatch refine=fast|full) */
  gdouble fit;              /* refinement: fraction of the part's edge points found, 0..1 */
  gint id;                  /* the ROI meta's id: unique among the buffer's ROIs when
                             * dtt_buffer_add_detection attached it, so that
                             * gst_buffer_get_video_region_of_interest_meta_id() finds it */
} DttDetection;

/* Fills `out` from one ROI meta. ROIs without a "dtt" structure are read from their box and the
 * "detection" confidence, with from_dtt = FALSE. */
void dtt_detection_from_roi (GstVideoRegionOfInterestMeta *roi, DttDetection *out);

/* Number of ROI metas on `buffer`; the first `max` are written to `out` (which may be NULL). */
guint dtt_buffer_get_detections (GstBuffer *buffer, DttDetection *out, guint max);

/* One more than the largest id among the ROI metas of `buffer` (1 when it has none). */
gint dtt_buffer_next_roi_id (GstBuffer *buffer);

/* Attaches `d` as a ROI meta on a writable buffer, for a frame of frame_width x frame_height.
 * The ROI box is clipped to the frame; the "dtt" structure keeps the unclipped one. The meta's id
 * is one more than the largest id among the buffer's ROI metas (so 1, 2, ... on a buffer that had
 * none), which keeps ids unique within the buffer; elements that drop ROIs (dttnms) leave the
 * others' ids as they are. d->id is ignored. */
GstVideoRegionOfInterestMeta *dtt_buffer_add_detection (GstBuffer *buffer, const DttDetection *d,
                                                        guint frame_width, guint frame_height);

/* The same with the meta's id given (the caller keeps ids unique within the buffer): what
 * attaching many detections at once uses, to look at the buffer's metas only once. */
GstVideoRegionOfInterestMeta *dtt_buffer_add_detection_with_id (GstBuffer *buffer, const DttDetection *d,
                                                                guint frame_width, guint frame_height, gint id);

/* Sets the detection's contour on its ROI (`roi`, as dtt_buffer_add_detection returned it): n
 * points as x0, y0, x1, y1, ... in pixels. */
void dtt_detection_set_contour (GstVideoRegionOfInterestMeta *roi, const gfloat *xy, guint n);

/* The contour of a detection read by dtt_detection_from_roi, when the ROI carries one (dttmatch
 * contour=true): returns the number of points; the first `max` are written to `xy` as x0, y0,
 * x1, y1, ... (xy may be NULL). 0 when there is none. */
guint dtt_detection_get_contour (const DttDetection *d, gfloat *xy, guint max);

G_END_DECLS
