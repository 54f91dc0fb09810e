"""MCAP record headers claiming impossible sizes: an error naming the file and the
record, never an allocation of the claimed size, never a silent success."""

from __future__ import annotations

import resource
import struct
from collections.abc import Iterator
from pathlib import Path

import pytest

from ermtrace.errors import InputError
from ermtrace.ingest import load
from ermtrace.ingest.readers.mcap import MAX_CHUNK_BYTES, McapSource
from tests.fuzz.corpus import mcap_record_offsets

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "sample_logs" / "4b4r-cdr.mcap"
CHUNK_HEAD = 9 + 8 + 8  # opcode, length, message start and end times
TIB = 1 << 40


@pytest.fixture(scope="module")
def first_chunk() -> int:
    data = SAMPLE.read_bytes()
    return next(o for o in mcap_record_offsets(data)[:-1] if data[o] == 0x06)


@pytest.fixture(autouse=True)
def no_huge_allocation() -> Iterator[None]:
    """Address space capped at 4 GiB above what the process uses now: allocating what a
    header claims would fail loudly."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    status = Path("/proc/self/status")
    used = (
        next(
            (
                int(line.split()[1]) * 1024
                for line in status.read_text().splitlines()
                if line.startswith("VmSize:")
            ),
            0,
        )
        if status.exists()
        else 0
    )
    cap = used + (4 << 30)
    resource.setrlimit(resource.RLIMIT_AS, (cap if hard < 0 or hard > cap else hard, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def damaged(tmp_path: Path, offset: int, value: int, keep: int | None = None) -> Path:
    data = bytearray(SAMPLE.read_bytes())
    struct.pack_into("<Q", data, offset, value)
    path = tmp_path / "log.mcap"
    path.write_bytes(bytes(data[:keep]))
    return path


def test_chunk_claiming_1_tib_uncompressed(tmp_path: Path, first_chunk: int) -> None:
    path = damaged(tmp_path, first_chunk + CHUNK_HEAD, TIB)
    with pytest.raises(InputError, match=r"claims 1,099,511,627,776 bytes uncompressed") as info:
        load(path)
    assert info.value.path == str(path)
    assert f"chunk at byte {first_chunk}" in str(info.value)


def test_record_length_of_2_63(tmp_path: Path, first_chunk: int) -> None:
    path = damaged(tmp_path, first_chunk + 1, (1 << 63) - 1)
    with pytest.raises(InputError, match=r"length of 9,223,372,036,854,775,807 bytes"):
        load(path)


def test_header_record_length_of_2_63(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"damaged MCAP header record"):
        load(damaged(tmp_path, 9, (1 << 63) - 1))


def test_compressed_size_disagreeing_with_the_index(tmp_path: Path, first_chunk: int) -> None:
    data = SAMPLE.read_bytes()
    (name_len,) = struct.unpack_from("<I", data, first_chunk + CHUNK_HEAD + 12)
    path = damaged(tmp_path, first_chunk + CHUNK_HEAD + 16 + name_len, TIB)
    with pytest.raises(InputError, match=r"claims 1,099,511,627,776 bytes of compressed records"):
        load(path)


def test_chunk_claiming_1_tib_in_a_cut_file(tmp_path: Path, first_chunk: int) -> None:
    """No summary: the front-to-back walk checks each chunk before decompressing it."""
    path = damaged(tmp_path, first_chunk + CHUNK_HEAD, TIB, keep=SAMPLE.stat().st_size - 300)
    with pytest.raises(InputError, match=f"at most {MAX_CHUNK_BYTES:,} are read"):
        load(path)


def test_record_running_past_the_end_of_a_cut_file_is_where_it_was_cut(
    tmp_path: Path, first_chunk: int
) -> None:
    size = SAMPLE.stat().st_size
    path = damaged(tmp_path, first_chunk + 1, (1 << 63) - 1, keep=size - 300)
    with pytest.raises(InputError, match=f"no complete message before byte {first_chunk:,}"):
        load(path)


def test_damaged_summary_warns_and_reads_the_data_section(tmp_path: Path) -> None:
    data = SAMPLE.read_bytes()
    stats = next(o for o in mcap_record_offsets(data)[:-1] if data[o] == 0x0B)
    path = damaged(tmp_path, stats + 1, (1 << 63) - 1)
    with McapSource(path) as src:
        topics = src.topics()
    assert sum(t.count for t in topics) > 0
    (warning,) = map(str, src.warnings)
    assert warning.startswith("MCAP summary is damaged") and "whole data section" in warning
    assert load(path).observations.equals(load(SAMPLE).observations)
