"""Chunk compression of a flight log, recompressed: CPU time and size per codec (docs/recording.md).

Reads every chunk of ``LOG`` (an indexed flight log, e.g. one kept by
``scripts/bench_train_realtime.py --keep-logs DIR``), decompresses it and compresses its
uncompressed bytes again with zstd at levels 3 (the ``mcap`` package's default) and 1 (the
flight log's, ``drone_link.flightlog.mcap_file.ZSTD_LEVEL``) and with lz4 (frame), apart for
the camera frames' chunks and the small topics' chunks. Prints, per group and codec, the CPU
time (best of ``--repeat``), the compressed size and the throughput.

    .venv/bin/python scripts/bench_chunk_compression.py LOG [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import lz4.frame
import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

from drone_link.flightlog.writer import FRAME_TOPICS

CODECS: dict[str, Callable[[bytes], bytes]] = {
    "zstd level 3": zstandard.ZstdCompressor(level=3).compress,
    "zstd level 1": zstandard.ZstdCompressor(level=1).compress,
    "lz4": lz4.frame.compress,
}


def chunks_by_group(path: Path) -> dict[str, list[bytes]]:
    """Uncompressed chunk data of ``path``: ``frames`` (chunks holding camera frames) and
    ``small`` (the others)."""
    groups: dict[str, list[bytes]] = {"frames": [], "small": []}
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
        if summary is None:
            raise SystemExit(f"{path}: no summary (run 'hapteleop recover' first)")
        topics = {c.id: c.topic for c in summary.channels.values()}
        for index in summary.chunk_indexes:
            f.seek(index.chunk_start_offset)
            records = StreamReader(f, skip_magic=True, emit_chunks=True).records
            chunk = next(r for r in records if isinstance(r, Chunk))
            if chunk.compression == "zstd":
                data = zstandard.decompress(chunk.data, max_output_size=chunk.uncompressed_size)
            elif chunk.compression == "lz4":
                data = lz4.frame.decompress(chunk.data)
            else:
                data = chunk.data
            frames = any(topics[c] in FRAME_TOPICS for c in index.message_index_offsets)
            groups["frames" if frames else "small"].append(data)
    return groups


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log", type=Path, help="an indexed flight log (.mcap)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per codec (best kept)")
    args = parser.parse_args()
    if not args.log.is_file():
        raise SystemExit(f"{args.log}: no such file")
    for group, chunks in chunks_by_group(args.log).items():
        raw = sum(map(len, chunks))
        print(f"{group}: {len(chunks)} chunks, {raw / 1e6:.1f} MB uncompressed")
        for name, compress in CODECS.items():
            best, size = float("inf"), 0
            for _ in range(max(1, args.repeat)):
                t0 = time.process_time()
                size = sum(len(compress(c)) for c in chunks)
                best = min(best, time.process_time() - t0)
            print(
                f"  {name:13s} {best:6.3f} s CPU  {size / 1e6:6.2f} MB ({size / raw:5.1%})  "
                f"{raw / best / 1e6 if best > 0 else float('inf'):5.0f} MB/s"
            )


if __name__ == "__main__":
    main()
