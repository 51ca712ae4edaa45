"""The benchmark command runs and records what it measured (no timing is asserted here:
speed lives in benchmarks/, never in unit tests)."""
import json

from hertzflow import cli


def test_bench_writes_json_lines(tmp_path, capsys):
    out = tmp_path / "r.jsonl"
    code = cli.main(["bench", "--cases", "hertz-1d", "euler-2d", "--sizes", "32", "--steps", "2",
                     "--precision", "float64", "--no-peer", "--out", str(out)])
    assert code == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["case"] for r in rows] == ["hertz-1d", "euler-2d"]
    assert rows[1]["shape"] == [32, 32] and rows[1]["cells"] == 1024
    for r in rows:
        assert r["cell_updates_per_second"] > 0 and r["compile_seconds"] > 0
        assert r["jax_backend"] == "cpu" and r["cpu"] and r["version"]
    assert "Mcups" in capsys.readouterr().out


def test_bench_granular_cases(tmp_path):
    """The hyperelastic step is benchmarked too (the 3D case, granular-3d, compiles for ~20 s: not here)."""
    from hertzflow.bench import CASES, DEFAULT_SIZES

    assert "granular-3d" in CASES and DEFAULT_SIZES["granular-3d"]
    out = tmp_path / "g.jsonl"
    code = cli.main(["bench", "--cases", "granular-2d", "--sizes", "8", "--steps", "2",
                     "--precision", "float64", "--no-peer", "--out", str(out)])
    assert code == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["shape"] for r in rows] == [[8, 8]]


def test_bench_skips_a_grid_that_cannot_fit_in_memory(tmp_path, capsys):
    """Cells per axis apply to every axis: 10^6 in 2D is 10^12 cells, refused before any array is made."""
    out = tmp_path / "r.jsonl"
    code = cli.main(["bench", "--cases", "euler-2d", "--sizes", "1000000", "--steps", "2",
                     "--precision", "float64", "--no-peer", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "failed: grid.cells = [1000000, 1000000]" in printed and "GiB" in printed
    assert not out.exists() or not out.read_text().strip()
