#!/usr/bin/env python3
"""Runs a dtt pipeline from Python (gst-python) and reads each frame's detections in a pad probe.

The detections are the standard GstVideoRegionOfInterestMeta that dttmatch attaches (and dttnms
thins out): roi_type is the object, x/y/w/h the box clipped to the frame, and the "dtt" parameter
structure holds the matcher's details (score, template-id, rotation, scale, pose-R/pose-t, ...).

  usage: detect_probe.py MODEL VIDEO [--threshold T] [--json]

With --json each frame is printed as one JSON line {"frame": n, "detections": [...]}; otherwise
one line per detection. Needs python3-gst-1.0 and gir1.2-gst-plugins-base-1.0 (GstVideo), and
the dtt plugin on GStreamer's path (installed, or GST_PLUGIN_PATH=build/plugins/dtt).
"""
import argparse
import json
import sys

import gi

gi.require_version("Gst", "1.0")
gi.require_version("GstVideo", "1.0")
from gi.repository import GLib, Gst, GstVideo  # noqa: E402

# dttmatch numbers its ROIs 1, 2, ... (after dttnms, with gaps where it removed some): a frame
# with more candidates than this would be a model far out of its depth.
MAX_ROI_ID = 1 << 20


def roi_metas(buf):
    """The buffer's ROI metas. PyGObject cannot iterate a buffer's metas (foreach_meta hands the
    callback no meta), so this looks them up by id, which dttmatch keeps unique per buffer, and
    stops when it has them all. ROIs of other elements that share an id (GStreamer's default
    is 0 for all) are found once."""
    want = buf.get_n_meta(GstVideo.VideoRegionOfInterestMeta.get_info().api)
    found = []
    roi_id = 0
    while len(found) < want and roi_id < MAX_ROI_ID:
        meta = GstVideo.buffer_get_video_region_of_interest_meta_id(buf, roi_id)
        if meta is not None:
            found.append(meta)
        roi_id += 1
    return found


def detection(meta):
    """One ROI meta as a dict: the box, and the "dtt" structure's fields when it has one."""
    d = {"id": meta.id, "object": GLib.quark_to_string(meta.roi_type),
         "box": [meta.x, meta.y, meta.w, meta.h]}
    dtt = meta.get_param("dtt")
    if dtt is not None:
        for field in ("score", "rotation", "scale"):
            ok, value = dtt.get_double(field)
            if ok:
                d[field] = round(value, 3)
        ok, value = dtt.get_int("template-id")
        if ok:
            d["template_id"] = value
    return d


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("model", help="a .dtt model (dtt-train --output)")
    ap.add_argument("video", help="a video file GStreamer can decode")
    ap.add_argument("--threshold", type=float, default=None, help="dttmatch threshold, percent")
    ap.add_argument("--json", action="store_true", help="one JSON line per frame")
    args = ap.parse_args()

    Gst.init(None)
    if Gst.ElementFactory.find("dttmatch") is None:
        sys.exit("detect_probe: the dtt plugin is not on GStreamer's path (GST_PLUGIN_PATH)")
    threshold = "" if args.threshold is None else f" threshold={args.threshold}"
    desc = (f'filesrc name=src ! decodebin ! videoconvert ! video/x-raw,format=BGR ! '
            f'dttgradient name=grad ! dttmatch name=match{threshold} ! dttnms name=nms ! fakesink sync=false')
    pipeline = Gst.parse_launch(desc)
    pipeline.get_by_name("src").set_property("location", args.video)
    pipeline.get_by_name("grad").set_property("model", args.model)
    pipeline.get_by_name("match").set_property("model", args.model)

    frames = [0]

    def on_buffer(pad, info):
        buf = info.get_buffer()
        dets = [detection(m) for m in roi_metas(buf)]
        if args.json:
            print(json.dumps({"frame": frames[0], "detections": dets}), flush=True)
        else:
            for d in dets:
                print(f"frame {frames[0]}: #{d['id']} {d['object']} {d.get('score', 0):.1f}% box {d['box']}")
        frames[0] += 1
        return Gst.PadProbeReturn.OK

    pipeline.get_by_name("nms").get_static_pad("src").add_probe(Gst.PadProbeType.BUFFER, on_buffer)

    loop = GLib.MainLoop()
    failed = []

    def on_message(bus, msg):
        if msg.type == Gst.MessageType.ERROR:
            err, _ = msg.parse_error()
            failed.append(err.message)
            loop.quit()
        elif msg.type == Gst.MessageType.EOS:
            loop.quit()

    bus = pipeline.get_bus()
    bus.add_signal_watch()
    bus.connect("message", on_message)
    pipeline.set_state(Gst.State.PLAYING)
    try:
        loop.run()
    finally:
        pipeline.set_state(Gst.State.NULL)
        bus.remove_signal_watch()
    if failed:
        sys.exit(f"detect_probe: {failed[0]}")
    print(f"{frames[0]} frames", file=sys.stderr)


if __name__ == "__main__":
    main()
