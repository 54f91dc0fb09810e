"""Property-based fuzzing of every reader and of the mapping parser (hypothesis).

Each reader gets a valid log damaged by hypothesis: cut at a record boundary (MCAP and
ROS 1 records are walked, CSV rows counted) or anywhere, bytes flipped, ranges
zeroed, record-length fields set to extreme values, sidecars and metadata nested
deep. The property: reading either succeeds or raises an ermtrace error whose message
is one terminal-safe line naming the file; never another exception, never a hang (an
alarm bounds each read). Bounded and derandomized, so ``make test`` stays fast and
every CI run tries the same inputs; ``HYPOTHESIS_PROFILE=fuzz-long`` tries many more.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ermtrace.errors import ErmtraceError
from ermtrace.ingest import build_mapping, load, load_mapping_file
from tests.fuzz.corpus import mcap_record_offsets, ros1_record_offsets
from tests.fuzz.run import Hang, bounded
from tests.ingest.synth import Synth, write_mcap_raw

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"
READ_SECONDS = 120.0
"""A read taking longer than this is a hang (the logs here read in about a second; the
margin is for a loaded CI machine)."""
EXTREMES = [0, 1, 2**31 - 1, 2**32 - 1, 2**32, 2**40, 2**63 - 1, 2**64 - 1]

settings.register_profile(
    "fuzz-quick",
    max_examples=12,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.register_profile("fuzz-long", parent=settings.get_profile("fuzz-quick"), max_examples=300)
FUZZ = settings.get_profile(
    "fuzz-long" if os.environ.get("HYPOTHESIS_PROFILE") == "fuzz-long" else "fuzz-quick"
)


def assert_handled(read: Callable[[], object], names: set[str]) -> None:
    """``read()`` succeeds, or fails with one ermtrace error line naming one of ``names``."""
    try:
        with bounded(READ_SECONDS):
            read()
    except Hang:
        pytest.fail(f"no answer in {READ_SECONDS} s")
    except ErmtraceError as exc:
        line = exc.one_line() if hasattr(exc, "one_line") else str(exc)
        assert "\n" not in line and len(line) < 4100, line
        assert not any(ord(c) < 32 for c in line), line
        assert any(n in line for n in names), f"names no file: {line}"


# --------------------------------------------------------------------------- the logs


@pytest.fixture(scope="module")
def ros1_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ros1mcap") / "ros1.mcap"
    write_mcap_raw(Synth(seed=3, seconds=4), path, "ros1")
    return path


ROS1_MCAP_MAPPING = build_mapping(
    robot_topic="/robot_pose", objects=("/objects2d/*",), action_topic="/decision"
)


def damage_strategy(data: bytes, boundaries: list[int]) -> st.SearchStrategy[bytes]:
    """Cuts at record boundaries or anywhere, bit flips, zeroed ranges, extreme
    values written over a record's length field."""
    n = len(data)

    def cut(at: int) -> bytes:
        return data[:at]

    def flip(pos: int, bit: int) -> bytes:
        buf = bytearray(data)
        buf[pos] ^= 1 << bit
        return bytes(buf)

    def zero(pos: int, size: int) -> bytes:
        buf = bytearray(data)
        buf[pos : pos + size] = bytes(len(buf[pos : pos + size]))
        return bytes(buf)

    def extreme(boundary: int, value: int, width: int) -> bytes:
        buf = bytearray(data)
        at = min(boundary + 1, n - width)
        buf[at : at + width] = value.to_bytes(8, "little")[:width]
        return bytes(buf)

    ways = [
        st.builds(cut, st.sampled_from(boundaries)),
        st.builds(cut, st.integers(0, n - 1)),
        st.builds(flip, st.integers(0, n - 1), st.integers(0, 7)),
        st.builds(zero, st.integers(0, n - 1), st.sampled_from([8, 64, 2048])),
    ]
    if boundaries:
        ways.append(
            st.builds(
                extreme,
                st.sampled_from(boundaries),
                st.sampled_from(EXTREMES),
                st.sampled_from([4, 8]),
            )
        )
    return st.one_of(ways)


def _binary_case(name: str, src: Path, walker: Callable[[bytes], list[int]] | None):
    data = src.read_bytes()
    boundaries = sorted(set(walker(data))) if walker else [len(data) // 4 * k for k in range(1, 4)]
    return pytest.param(name, src, data, boundaries, id=name)


BINARY = [
    _binary_case("mcap-cdr", SAMPLES / "4b4r-cdr.mcap", mcap_record_offsets),
    _binary_case("mcap-json", SAMPLES / "4b4r-json.mcap", mcap_record_offsets),
    _binary_case("ros1-bag", SAMPLES / "4b4r.bag", ros1_record_offsets),
    _binary_case("parquet", SAMPLES / "4b4r-parquet.parquet", None),
]


@pytest.mark.parametrize(("name", "src", "data", "boundaries"), BINARY)
def test_damaged_binary_log_is_handled(
    name: str, src: Path, data: bytes, boundaries: list[int], tmp_path: Path
) -> None:
    @FUZZ
    @given(damaged=damage_strategy(data, boundaries))
    def check(damaged: bytes) -> None:
        folder = tmp_path / "case"
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir()
        if name == "parquet":  # the siblings come along, undamaged
            for sib in SAMPLES.glob("4b4r-parquet.*.parquet"):
                shutil.copy(sib, folder / sib.name.replace("4b4r-parquet", "log"))
        path = folder / ("log" + src.suffix)
        path.write_bytes(damaged)
        assert_handled(lambda: load(path), {path.name})

    check()


def test_damaged_ros1_encoded_mcap_is_handled(ros1_mcap: Path, tmp_path: Path) -> None:
    data = ros1_mcap.read_bytes()

    @FUZZ
    @given(damaged=damage_strategy(data, mcap_record_offsets(data)))
    def check(damaged: bytes) -> None:
        path = tmp_path / "log.mcap"
        path.write_bytes(damaged)
        assert_handled(lambda: load(path, ROS1_MCAP_MAPPING), {path.name})

    check()


@pytest.mark.parametrize("storage", ["4b4r-ros2-sqlite3", "4b4r-ros2-mcap"])
def test_damaged_ros2_bag_is_handled(storage: str, tmp_path: Path) -> None:
    src = SAMPLES / storage
    store = next(p for p in src.iterdir() if p.suffix in (".db3", ".mcap"))
    data = store.read_bytes()
    walker = mcap_record_offsets if store.suffix == ".mcap" else None
    boundaries = walker(data) if walker else [4096 * k for k in range(1, len(data) // 4096)]
    meta = (src / "metadata.yaml").read_text()

    @FUZZ
    @given(
        damaged=damage_strategy(data, boundaries),
        metadata=st.one_of(
            st.just(meta),
            st.builds(lambda k: meta[:k], st.integers(0, len(meta))),
            st.sampled_from(["", "[" * 5000, "a: " + "{b: " * 200 + "1" + "}" * 200, "- 1\n"]),
        ),
    )
    def check(damaged: bytes, metadata: str) -> None:
        bag = tmp_path / "bag"
        shutil.rmtree(bag, ignore_errors=True)
        shutil.copytree(src, bag)
        (bag / store.name).write_bytes(damaged)
        (bag / "metadata.yaml").write_text(metadata)
        assert_handled(lambda: load(bag), {bag.name, store.name, "metadata.yaml"})

    check()


# --------------------------------------------------------------------------- CSV


CSV_SRC = SAMPLES / "4b4r-csv.csv"
CSV_LINES = CSV_SRC.read_text().splitlines(keepends=True)[:400]  # 50 steps of 8 objects
CSV_HEADER = CSV_LINES[0].rstrip("\n").split(",")
EXTREME_CELLS = st.sampled_from(
    ["nan", "inf", "-inf", "1e308", "-1e308", "1e400", "", "9" * 400, "\x1b[31m", "robot", "é"]
)


@FUZZ
@given(
    cut=st.integers(1, len(CSV_LINES)),
    mid_row=st.booleans(),
    cells=st.lists(st.tuples(st.integers(1, 399), st.integers(0, 9), EXTREME_CELLS), max_size=6),
    sidecar=st.sampled_from(["keep", "none", "deep", "list", "garbage"]),
)
def test_damaged_csv_is_handled(
    cut: int, mid_row: bool, cells: list[tuple[int, int, str]], sidecar: str, tmp_path_factory
) -> None:
    folder = tmp_path_factory.mktemp("csv")
    rows = [line.rstrip("\n").split(",") for line in CSV_LINES[:cut]]
    for r, c, value in cells:
        if r < len(rows) and c < len(rows[r]):
            rows[r][c] = value
    text = "\n".join(",".join(r) for r in rows) + "\n"
    if mid_row:
        text = text[: max(1, len(text) - len(CSV_LINES[cut - 1]) // 2)]
    path = folder / "log.csv"
    path.write_text(text)
    meta = (SAMPLES / "4b4r-csv.meta.json").read_text()
    side = {
        "keep": meta,
        "deep": "[" * 100_000 + "]" * 100_000,
        "list": "[1, 2, 3]",
        "garbage": "{not json",
    }.get(sidecar)
    if side is not None:
        (folder / "log.meta.json").write_text(side)
    assert_handled(lambda: load(path), {path.name, "log.meta.json"})


# --------------------------------------------------------------------------- Parquet metadata


@FUZZ
@given(
    value=st.one_of(
        st.sampled_from(["[" * 50_000 + "]" * 50_000, "[1, 2]", "7", "null", '"x"', "{"]),
        st.recursive(
            st.one_of(st.none(), st.integers(), st.floats(), st.text(max_size=20)),
            lambda inner: st.one_of(
                st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=8), inner, max_size=3)
            ),
            max_leaves=40,
        ).map(json.dumps),
    )
)
def test_parquet_metadata_is_handled(value: str, tmp_path_factory) -> None:
    import pyarrow.parquet as pq

    folder = tmp_path_factory.mktemp("pqmeta")
    table = pq.read_table(SAMPLES / "4b4r-parquet.parquet")
    meta = dict(table.schema.metadata or {})
    key = next((k for k in meta if k in (b"simgen", b"ermtrace")), b"simgen")
    path = folder / "log.parquet"
    pq.write_table(table.replace_schema_metadata({**meta, key: value.encode()}), path)
    for sib in SAMPLES.glob("4b4r-parquet.*.parquet"):
        shutil.copy(sib, folder / sib.name.replace("4b4r-parquet", "log"))
    assert_handled(lambda: load(path), {path.name})


# --------------------------------------------------------------------------- mapping files

KEYS = [
    "robot_topic",
    "objects",
    "action_topic",
    "max_age",
    "step_period",
    "dead_band",
    "cmd_vel_topic",
    "bumper_topic",
    "stamp",
    "renames",
    "actions",
]
TOML_VALUES = st.one_of(
    st.sampled_from(
        [
            "inf",
            "-inf",
            "nan",
            "1e300",
            "-1",
            "0",
            "1e-300",
            '"robot"',
            '"/[unclosed"',
            "[1, [2, [3]]]",
            "[" * 2000 + "]" * 2000,
            '"' + "x" * 5000 + '"',
            "{a = {b = {c = 1}}}",
            "true",
            "1979-05-27T07:32:00Z",
        ]
    ),
    st.integers(-(2**70), 2**70).map(str),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.text(max_size=30).map(json.dumps),
)


@FUZZ
@given(
    entries=st.lists(st.tuples(st.sampled_from(KEYS), TOML_VALUES), max_size=6),
    tables=st.integers(0, 300),
    junk=st.binary(max_size=40),
)
def test_mapping_parser_is_handled(
    entries: list[tuple[str, str]], tables: int, junk: bytes, tmp_path_factory
) -> None:
    folder = tmp_path_factory.mktemp("map")
    path = folder / "map.toml"
    text = "".join(f"{k} = {v}\n" for k, v in entries)
    text += "".join(f"[{'.'.join(['t'] * k)}]\n" for k in range(1, tables + 1))
    path.write_bytes(text.encode() + (junk if tables % 3 == 0 else b""))
    assert_handled(lambda: load_mapping_file(path), {path.name})
