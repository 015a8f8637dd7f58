#!/usr/bin/env python3
"""N streams on one machine: N replayed clips, each through the full pipeline and dttpublish to
one mosquitto broker, for N in --streams. Prints frames per second per stream and in total, CPU
per stream, the broker's message rate and CPU, and writes the numbers as JSON.

Run by bench/streams/run.sh, which makes the clip and the model."""
import argparse, json, os, resource, shutil, signal, socket, statistics, subprocess, sys, tempfile, threading, time


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def proc_cpu_s(pid):
    """user + system CPU seconds of a running process, from /proc."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Counter(threading.Thread):
    """mosquitto_sub printing one topic per message; counts per topic with arrival times."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.p = subprocess.Popen(["mosquitto_sub", "-h", "127.0.0.1", "-p", str(port), "-q", "1",
                                   "-t", "dtt/+/detections", "-F", "%t"], stdout=subprocess.PIPE, text=True)
        self.times, self.per_topic, self.lock = [], {}, threading.Lock()

    def run(self):
        for line in self.p.stdout:
            t = time.monotonic()
            with self.lock:
                self.times.append(t)
                self.per_topic.setdefault(line.strip(), []).append(t)

    def snapshot(self):
        with self.lock:
            return list(self.times), {k: list(v) for k, v in self.per_topic.items()}

    def stop(self):
        self.p.terminate()
        self.p.wait()


def pipeline(args, k, port):
    # --pin: stream k on core k mod cores, as a deployment with one core a stream would run it.
    pin = ["taskset", "-c", str(k % os.cpu_count())] if args.pin else []
    return pin + ["gst-launch-1.0", "-q", "filesrc", f"location={args.clip}", "!", "decodebin", "!", "videoconvert", "!",
            "video/x-raw,format=BGR", "!", "dttgradient", f"model={args.model}", "!", "dttmatch",
            f"model={args.model}", "threads=1", f"threshold={args.threshold}", "!", "dttnms", "!", "dttpublish",
            f"address=127.0.0.1:{port}", f"stream-id=s{k}", "qos=1", "!", "fakesink", "sync=false"]


def run_streams(args, n, port, counter):
    before, before_topics = counter.snapshot()
    t0 = time.monotonic()
    procs = [subprocess.Popen(pipeline(args, k, port), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for k in range(n)]
    walls, cpus = [], []
    for p in procs:
        _, status, ru = os.wait4(p.pid, 0)
        walls.append(time.monotonic() - t0)
        cpus.append(ru.ru_utime + ru.ru_stime)
        p.returncode = os.waitstatus_to_exitcode(status)
        if p.returncode != 0:
            sys.exit(f"streams: a pipeline failed: {p.stderr.read()}")
    wall = max(walls)
    # The broker's last messages may trail the pipelines by a little.
    expected = len(before) + n * args.frames
    deadline = time.monotonic() + 10
    while len(counter.snapshot()[0]) < expected and time.monotonic() < deadline:
        time.sleep(0.05)
    times, topics = counter.snapshot()
    got = times[len(before):]
    # Steady rate per stream, start-up left out: its messages' arrivals, first to last.
    steady = []
    for k in range(n):
        ts = topics.get(f"dtt/s{k}/detections", [])[len(before_topics.get(f"dtt/s{k}/detections", [])):]
        steady.append((len(ts) - 1) / (ts[-1] - ts[0]) if len(ts) > 1 and ts[-1] > ts[0] else 0.0)
    rate = (len(got) - 1) / (got[-1] - got[0]) if len(got) > 1 and got[-1] > got[0] else 0.0
    return {"streams": n, "wall_s": wall, "fps_per_stream": [args.frames / w for w in walls],
            "fps_total": n * args.frames / wall, "steady_fps_per_stream": steady,
            "steady_fps_total": sum(steady), "cpu_s_per_stream": cpus,
            "cpu_per_stream": [c / w for c, w in zip(cpus, walls)], "messages": len(got),
            "messages_expected": n * args.frames, "broker_msgs_per_s": rate}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clip", required=True, help="recorded clip (AVI of JPEG frames)")
    ap.add_argument("--frames", type=int, required=True, help="frames in the clip")
    ap.add_argument("--model", required=True)
    ap.add_argument("--threshold", type=float, default=75)
    ap.add_argument("--streams", default="1,2,4", help="comma-separated stream counts")
    ap.add_argument("--repeats", type=int, default=3, help="runs per stream count (the median is reported)")
    ap.add_argument("--pin", action="store_true", help="pin stream k to core k mod cores (taskset)")
    ap.add_argument("--json", help="write the results here")
    args = ap.parse_args()
    mosquitto = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
    if args.pin and not shutil.which("taskset"):
        sys.exit("streams: --pin needs taskset (Debian package util-linux)")
    if not os.access(mosquitto, os.X_OK) or not shutil.which("mosquitto_sub"):
        sys.exit("streams: needs mosquitto and mosquitto_sub (Debian packages mosquitto, mosquitto-clients)")
    port = free_port()
    tmp = tempfile.mkdtemp(prefix="dtt-streams-")
    conf = os.path.join(tmp, "mosquitto.conf")
    with open(conf, "w") as f:
        f.write(f"listener {port} 127.0.0.1\nallow_anonymous true\nmax_queued_messages 100000\n")
    broker = subprocess.Popen([mosquitto, "-c", conf], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(200):
            try:
                socket.create_connection(("127.0.0.1", port), 0.1).close()
                break
            except OSError:
                time.sleep(0.02)
        counter = Counter(port)
        counter.start()
        time.sleep(0.3)
        results = []
        for n in [int(x) for x in args.streams.split(",")]:
            runs = []
            for _ in range(args.repeats):
                cpu0 = proc_cpu_s(broker.pid)
                r = run_streams(args, n, port, counter)
                r["broker_cpu"] = (proc_cpu_s(broker.pid) - cpu0) / r["wall_s"]
                runs.append(r)
            med = sorted(runs, key=lambda r: r["fps_total"])[len(runs) // 2]
            med["fps_total_runs"] = [r["fps_total"] for r in runs]
            results.append(med)
            lost = med["messages_expected"] - med["messages"]
            print(f"streams: N={n}: {med['fps_total']:.1f} fps in total (runs "
                  + ", ".join(f"{x:.1f}" for x in med["fps_total_runs"]) + "), per stream "
                  + "/".join(f"{x:.1f}" for x in med["fps_per_stream"]) + " fps, CPU per stream "
                  + "/".join(f"{x:.2f}" for x in med["cpu_per_stream"]) + " cores, broker "
                  f"{med['broker_msgs_per_s']:.0f} msg/s at {med['broker_cpu']:.3f} cores, "
                  f"{med['messages']}/{med['messages_expected']} messages; steady "
                  f"{med['steady_fps_total']:.1f} fps in total", flush=True)
            if lost:
                print(f"streams: N={n}: {lost} messages did not reach the subscriber", flush=True)
        base = results[0]["fps_total"]
        for r in results:
            r["speedup"] = r["fps_total"] / base
            r["steady_speedup"] = r["steady_fps_total"] / results[0]["steady_fps_total"]
        print("streams: total throughput against one stream: "
              + ", ".join(f"N={r['streams']}: {r['speedup']:.2f}x" for r in results)
              + " (steady: " + ", ".join(f"{r['steady_speedup']:.2f}x" for r in results) + ")")
        counter.stop()
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"cores": os.cpu_count(), "frames": args.frames, "model": args.model, "pinned": args.pin,
                           "results": results}, f, indent=1)
    finally:
        broker.send_signal(signal.SIGTERM)
        broker.wait()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
