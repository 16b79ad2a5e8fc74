"""The pure pieces of scripts/bench_peers.py: the derived no-AA recipe and the verdicts it prints.

The benchmark itself (pyrender, OSMesa, Blender) is not run here: it is a measurement, not a test.
"""

import importlib.util

import pytest

from conftest import REPO


def load_bench():
    spec = importlib.util.spec_from_file_location("bench_peers", REPO / "scripts" / "bench_peers.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bench = load_bench()


def test_no_aa_recipe_changes_only_the_antialiasing_line():
    text = (REPO / "manifests" / "pdhuman.toml").read_text()
    derived = bench.derive_no_aa_recipe(text)
    changed = [(a, b) for a, b in zip(text.splitlines(), derived.splitlines()) if a != b]
    (default_line,) = [line for line in text.splitlines() if line.startswith("antialiasing = ")]
    assert default_line != 'antialiasing = "none"'
    assert changed == [(default_line, 'antialiasing = "none"')]
    assert len(derived.splitlines()) == len(text.splitlines())


@pytest.mark.parametrize("text", ['[image]\nwidth = 512\n', '[image]\nantialiasing = "msaa4"\nantialiasing = "none"\n'])
def test_no_aa_recipe_refuses_a_recipe_without_exactly_one_antialiasing_line(text):
    with pytest.raises(bench.BenchError, match="exactly once"):
        bench.derive_no_aa_recipe(text)


def test_ratios_compare_cycles_seconds_per_frame_with_seconds_per_sample():
    rates = {"pdhuman_default": 13.0, "pdhuman_none": 26.0, "peer": 5.0}
    rows = {name: (ratio, target, met) for name, ratio, target, met in bench.ratio_rows(rates, 60.0)}
    assert rows["pdhuman default / pyrender peer"] == pytest.approx((2.6, 3.0, False))
    assert rows["pdhuman no AA / pyrender peer"] == pytest.approx((5.2, 4.0, True))
    assert rows["Cycles s/frame / pdhuman default s/sample"] == pytest.approx((780.0, 700.0, True))


def test_table_gives_verdicts_on_end_to_end_rates_and_shows_loop_and_cpu_ratios_beside_them():
    end = {"pdhuman_default": 13.0, "pdhuman_none": 26.0, "peer": 5.0}
    loop = {"pdhuman_default": 16.0, "pdhuman_none": 32.0, "peer": 5.0}
    cpu = {"pdhuman_default": 0.1, "pdhuman_none": 0.05, "peer": 0.4}
    figures = {"end_to_end": end, "loop": loop, "cpu_s_per_sample": cpu, "cycles_s_per_frame": 60.0, "cycles_cpu_s_per_frame": 100.0}
    lines = bench.format_table(figures).splitlines()
    default_line = next(line for line in lines if line.startswith("pdhuman default / pyrender peer"))
    assert default_line.split()[-5:] == ["2.6x", "3.2x", "4.0x", "3x", "missed"]
    cycles_line = next(line for line in lines if line.startswith("Cycles s/frame"))
    assert cycles_line.split()[-5:] == ["780.0x", "960.0x", "1000.0x", "700x", "met"]


def test_ratios_without_blender_leave_the_cycles_row_out():
    rows = bench.ratio_rows({"pdhuman_default": 13.0, "pdhuman_none": 26.0, "peer": 5.0})
    assert [name for name, *_ in rows] == ["pdhuman default / pyrender peer", "pdhuman no AA / pyrender peer"]


def test_progress_rate_is_read_from_the_final_progress_line():
    stderr = "warning: ...\ntrain: 40/100 samples, 9.0/s, ETA 7 s\ntrain: 100/100 samples, 12.9/s, ETA 0 s, 15 draws rejected\n"
    assert bench.progress_rate(stderr) == 12.9
    with pytest.raises(bench.BenchError, match="no final progress line"):
        bench.progress_rate("train: 40/100 samples, 9.0/s, ETA 7 s\n")


def test_arguments_refuse_zero_counts():
    with pytest.raises(SystemExit):
        bench.parse_arguments(["--count", "0"])
    assert bench.parse_arguments(["--skip-blender"]).count == 300


def test_pairs_divide_each_pdhuman_run_by_the_peer_run_after_it():
    def run(rate):
        return {"end_to_end": rate}
    # Turns of two rounds: default, peer, no AA, peer; the machine slows down in round 2.
    runs = {
        "pdhuman_default": [run(40.0), run(20.0)],
        "pdhuman_none": [run(36.0), run(18.0)],
        "peer": [run(20.0), run(18.0), run(10.0), run(9.0)],
    }
    pairs = bench.paired_ratios(runs)
    assert pairs == {"pdhuman_default": [2.0, 2.0], "pdhuman_none": [2.0, 2.0]}
    lines = bench.format_pairs(pairs).splitlines()
    assert lines[0].startswith("pdhuman default / the peer after it")
    assert "2.0x" in lines[0] and "(rounds: 2.00, 2.00)" in lines[0]
