"""Decode the prototype's files with the official Python `mcap` + `mcap-protobuf-support`."""
import json, sys
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from google.protobuf.json_format import MessageToDict

def first_per_topic(path):
    seen = {}
    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = r.get_summary()
        counts = summary.statistics.channel_message_counts
        chans = {c.id: c for c in summary.channels.values()}
        schemas = {s.id: s for s in summary.schemas.values()}
        for schema, channel, message, proto in r.iter_decoded_messages():
            if channel.topic not in seen:
                seen[channel.topic] = (schema.name, message.log_time, proto)
        meta = [(m.name, dict(m.metadata)) for m in r.iter_metadata()]
        atts = [(a.name, a.media_type, len(a.data)) for a in r.iter_attachments()]
    return seen, {chans[k].topic: v for k, v in counts.items()}, meta, atts

for path in sys.argv[1:]:
    seen, counts, meta, atts = first_per_topic(path)
    print(f"== {path}")
    print("   counts:", counts, "| metadata:", meta, "| attachments:", atts)
    for topic, (schema, t, proto) in seen.items():
        d = MessageToDict(proto, preserving_proto_field_name=True, always_print_fields_with_no_presence=True)
        s = json.dumps(d)
        print(f"   {topic} [{schema}] log_time={t}: {s[:400]}{'...' if len(s) > 400 else ''}")
        if topic == "/naxle/wheels":
            print(f"      plot path /naxle/wheels.wheels[0].slip_ratio -> {proto.wheels[0].slip_ratio!r}; "
                  f"fields: {[f.name for f in proto.wheels[0].DESCRIPTOR.fields]}")
