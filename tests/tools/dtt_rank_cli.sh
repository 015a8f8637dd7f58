#!/usr/bin/env bash
# dtt-rank on the command line: the committed network over a model's objects, options, and the
# exit codes and messages of bad input; dtt-detect --rank --proposals and --verify.
# Usage: dtt_rank_cli.sh DTT_RANK DTT_TRAIN DTT_DETECT
set -euo pipefail
rank=$1 train=$2 detect=$3
root=$(cd "$(dirname "$0")/../.." && pwd)
net=$root/models/rank/lmo-rank.json
data=${DTT_DATA:-$DTT_DATA_DEFAULT}
frame=$data/lmo/test/000002/rgb/000017.png
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "dtt_rank_cli: $*" >&2; exit 1; }
py=${DTT_PYTHON:-/usr/bin/python3}

"$rank" --help | grep -q "Usage: dtt-rank" || fail "--help"
set +e
"$rank" "$frame" 2>"$work/e"; [ $? = 2 ] || fail "no --net: want exit 2"
"$rank" --net /nonexistent.json "$frame" 2>"$work/e"; [ $? = 1 ] || fail "missing net: want exit 1"
grep -q "/nonexistent.json: cannot open" "$work/e" || fail "missing net: $(cat "$work/e")"
"$rank" --net "$net" "$work/none.png" 2>"$work/e"; [ $? = 1 ] || fail "missing image: want exit 1"
grep -q "$work/none.png: cannot read the image" "$work/e" || fail "missing image: $(cat "$work/e")"
"$rank" --net "$net" --top-k x "$frame" 2>/dev/null; [ $? = 2 ] || fail "bad --top-k: want exit 2"
"$rank" --net "$net" --box 1,2,0,4 "$frame" 2>/dev/null; [ $? = 2 ] || fail "bad --box: want exit 2"
"$rank" --net "$net" --objects duck,unicorn "$frame" 2>"$work/e"; [ $? = 2 ] || fail "unknown object: want exit 2"
set -e

# Every object, best first, scores summing to 1; --top-k and --box; the timing field.
"$rank" --net "$net" --timing "$frame" "$frame" > "$work/all.jsonl"
"$py" - "$work/all.jsonl" <<'PY'
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
assert len(lines) == 2 and lines[0]["ranking"] == lines[1]["ranking"], lines
r = lines[0]["ranking"]
assert len(r) == 8 and abs(sum(x["score"] for x in r) - 1) < 1e-4, r
assert all(r[i]["score"] >= r[i + 1]["score"] for i in range(7)), r
assert lines[0]["ms"] > 0
PY
[ "$("$rank" --net "$net" --top-k 2 --box 300,180,60,70 "$frame" | "$py" -c 'import json,sys; print(len(json.load(sys.stdin)["ranking"]))')" = 2 ] || fail "--top-k 2"

# A model's objects: those the network knows are ranked, the others named on stderr.
"$train" --image "$root/examples/data/pin/train.png" --auto-mask --name duck --output "$work/m.dtt" 2>/dev/null
"$train" --image "$root/examples/data/pin/train.png" --auto-mask --name pin --output "$work/m.dtt" 2>/dev/null
"$rank" --net "$net" --model "$work/m.dtt" "$frame" > "$work/m.jsonl" 2>"$work/e"
grep -q 'object "pin" has no prototype' "$work/e" || fail "the unknown model object is not named: $(cat "$work/e")"
"$py" -c 'import json,sys; r=json.load(open(sys.argv[1]))["ranking"]; assert [x["object"] for x in r]==["duck"] and abs(r[0]["score"]-1)<1e-6, r' "$work/m.jsonl"

# dtt-detect --rank --proposals: the regions the engine proposes, each ranked on its own (the
# whole image, box null, when it proposes none); --proposals needs --rank.
"$detect" --model "$work/m.dtt" --rank "$net" --proposals 3 --proposal-threshold 60 --search first-match \
  "$root/examples/data/pin/train.png" "$frame" > "$work/p.jsonl"
"$py" - "$work/p.jsonl" <<'PY'
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
assert len(lines) == 2, lines
for line in lines:
    rs = line["rankings"]
    assert 1 <= len(rs) <= 3 and "ranking" not in line, line
    for r in rs:
        assert r["box"] is None or (len(r["box"]) == 4 and r["box"][2] > 0 and r["box"][3] > 0), r
        assert [x["object"] for x in r["ranking"]] == ["duck"], r
# The part's own training image: it is proposed there, not the whole image.
assert any(r["box"] is not None for r in lines[0]["rankings"]), lines[0]
PY
set +e
"$detect" --model "$work/m.dtt" --proposals 3 "$frame" 2>"$work/e" >/dev/null; [ $? = 2 ] || fail "--proposals without --rank: want exit 2"
grep -q "needs --rank" "$work/e" || fail "--proposals without --rank: $(cat "$work/e")"
"$detect" --model "$work/m.dtt" --rank "$net" --proposal-threshold 60 "$frame" 2>"$work/e" >/dev/null; [ $? = 2 ] || fail "--proposal-threshold without --proposals: want exit 2"
grep -q "need --proposals" "$work/e" || fail "--proposal-threshold without --proposals: $(cat "$work/e")"
"$detect" --model "$work/m.dtt" --verify-weight 3 "$frame" 2>"$work/e" >/dev/null; [ $? = 2 ] || fail "--verify-weight without --verify: want exit 2"
grep -q "needs --verify" "$work/e" || fail "--verify-weight without --verify: $(cat "$work/e")"
"$detect" --model "$work/m.dtt" --verify /nonexistent.json "$frame" 2>"$work/e" >/dev/null; [ $? = 1 ] || fail "missing --verify net: want exit 1"
grep -q "/nonexistent.json" "$work/e" || fail "missing --verify net: $(cat "$work/e")"
"$detect" --model "$work/m.dtt" --verify "$net" --verify-weight -1 "$frame" 2>/dev/null >/dev/null; [ $? = 2 ] || fail "bad --verify-weight: want exit 2"
set -e

# dtt-detect --verify: after NMS each detection the network knows loses W * ln(1/p) points and is
# dropped under the threshold; "pin" (no prototype) keeps its score; weight 0 changes nothing.
pin=$root/examples/data/pin/train.png
"$detect" --model "$work/m.dtt" --threshold 70 "$pin" "$frame" > "$work/v0.jsonl"
"$detect" --model "$work/m.dtt" --threshold 70 --verify "$net" --verify-weight 0 "$pin" "$frame" > "$work/v2.jsonl"
cmp -s "$work/v0.jsonl" "$work/v2.jsonl" || fail "--verify-weight 0 changed the detections"
# Every committed network: the 96 px one, and lmo-rank-fast (64 px) and lmo-rank-48, made for verification.
for n in "$net" "$root/models/rank/lmo-rank-fast.json" "$root/models/rank/lmo-rank-48.json"; do
"$detect" --model "$work/m.dtt" --threshold 70 --verify "$n" "$pin" "$frame" > "$work/v1.jsonl"
"$py" - "$work/v0.jsonl" "$work/v1.jsonl" <<'PY'
import json, sys
plain = [json.loads(l)["detections"] for l in open(sys.argv[1])]
ver = [json.loads(l)["detections"] for l in open(sys.argv[2])]
assert len(plain) == len(ver) == 2
key = lambda d: (d["object"], d["template_id"], tuple(d["box"]))
lowered = 0
for p, v in zip(plain, ver):
    before = {key(d): d["score"] for d in p}
    assert all(v[i]["score"] >= v[i + 1]["score"] for i in range(len(v) - 1)), v
    for d in v:
        assert key(d) in before and d["score"] >= 70, d
        if d["object"] == "pin":
            assert d["score"] == before[key(d)], d
        else:
            assert d["score"] <= before[key(d)] + 0.05, d
            lowered += d["score"] < before[key(d)] - 0.05
    pins = [d for d in p if d["object"] == "pin"]
    assert len([d for d in v if d["object"] == "pin"]) == len(pins)
assert sum(d["object"] == "duck" for p in plain for d in p) > 0, "no duck detection to verify"
assert lowered > 0 or sum(len(v) for v in ver) < sum(len(p) for p in plain), "verification changed nothing"
PY
done
echo "dtt_rank_cli: ok"
