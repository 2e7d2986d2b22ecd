#!/usr/bin/env python3
"""Decode every message of MCAP files with readers vinepilot did not write: the Python `mcap`
package with `mcap-ros2-support` (ROS 2 CDR against each channel's `ros2msg` schema) and
`mcap-protobuf-support` (Foxglove's protobuf schemas). Fails unless every channel of every file
decodes completely. Run by `cargo xtask ci` (step "python readers") on the MCAPs vinepilot
writes: `sim --bag`'s rosbag2 recording and the Foxglove `vinepilot.mcap` of `sim` and `bag`.

    python3 tests/readers/check_mcap.py FILE.mcap [FILE.mcap ...]
"""
import sys
from collections import Counter

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoder
from mcap_ros2.decoder import DecoderFactory as Ros2Decoder


def check(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[Ros2Decoder(), ProtobufDecoder()])
        summary = reader.get_summary()
        if summary is None:
            raise SystemExit(f"{path}: no summary section")
        channels = {c.id: c for c in summary.channels.values()}
        counts = Counter()
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            if decoded is None:
                raise SystemExit(f"{path}: {channel.topic}: message {message.sequence} did not decode")
            counts[channel.topic] += 1
        stats = summary.statistics
        for c in channels.values():
            want = stats.channel_message_counts.get(c.id, 0) if stats else None
            got = counts[c.topic]
            if got == 0 or (want is not None and got != want):
                raise SystemExit(f"{path}: {c.topic}: decoded {got} of {want} messages")
        total = sum(counts.values())
        print(f"{path}: {len(channels)} channels, {total} messages, all decoded "
              f"({', '.join(f'{t} {n}' for t, n in sorted(counts.items()))})")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    for p in sys.argv[1:]:
        check(p)
