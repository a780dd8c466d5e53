#!/usr/bin/env python3
"""Reads an MCAP file with the standard Python reader (`mcap`'s make_reader), as a user's
tool would, and prints one JSON line: whether it opened, its message count per topic, and the
error if it did not. Exit code 0 when the whole file was read.

    python read_mcap.py FILE.mcap
"""

import json
import sys

from mcap.reader import make_reader


def main():
    path = sys.argv[1]
    counts = {}
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            for _schema, channel, _message in reader.iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
        print(json.dumps({"ok": True, "counts": counts, "indexed": summary is not None}))
    except Exception as err:  # the reader's own error, reported as the result
        print(json.dumps({"ok": False, "error": f"{type(err).__name__}: {err}", "counts": counts}))
        sys.exit(1)


if __name__ == "__main__":
    main()
