"""Values in the protobuf files == values in naxle's v1 JSON file (bit-exact f64, incl. -0.0)."""
import json, math, sys
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

def v1():
    out = {}
    with open("case1-v1.mcap", "rb") as f:
        for _, ch, m in make_reader(f).iter_messages(topics=["/naxle/state", "/naxle/wheels"]):
            out[(ch.topic, m.log_time)] = json.loads(m.data)
    return out

ref = v1()
same = lambda a, b: a == b and math.copysign(1, a) == math.copysign(1, b)
for path in sys.argv[1:]:
    n = bad = 0
    with open(path, "rb") as f:
        for _, ch, m, p in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/naxle/state", "/naxle/wheels"]):
            r = ref[(ch.topic, m.log_time)]
            if ch.topic == "/naxle/state":
                pairs = list(zip(p.q, r["q"])) + list(zip(p.v, r["v"])) + list(zip(p.tau, r["tau"])) + [(p.t, r["t"])]
                assert len(p.q) == len(r["q"])
            else:
                pairs = [(getattr(pw, k), rw[k]) for pw, rw in zip(p.wheels, r["wheels"]) for k in rw if k != "side"]
            for a, b in pairs:
                n += 1
                bad += not same(float(a), float(b))
    print(f"{path}: {n} values compared, {bad} differ")
