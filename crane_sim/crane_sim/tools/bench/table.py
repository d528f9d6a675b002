"""The bench table (section, metric, value, target, met) and the timing targets it checks."""

from __future__ import annotations

import statistics
from typing import Any

from crane_sim.tools.bench.offline_loop import table_rows as offline_loop_rows

TARGETS = {
    "offline_rtf": 100.0,  # x real time, in-loop
    "offline_speedup_vs_paper": 5.0,  # x faster than scipy RK45 at equal or better accuracy
    "lockstep_rtf": 60.0,  # x real time, the loop (issue 36)
    "lockstep_of_floor": 0.8,  # the loop's rate over its floor's with the in-process work
    "can_lockstep_rtf": 20.0,  # x real time, the controller on the CAN bus (issue 36)
    "realtime_jitter_p99_ms": 1.0,  # with a second process loading one core
    "realtime_latency_p99_ms": 3.0,
    "study_speedup_2": 1.8,  # 2 local Dask workers over 1
    "study_variants_per_s": 10.0,  # envelope.yaml on 2 local workers (issue 36)
    "laws_s": 180.0,  # make laws (issue 36)
    "realtime_missed": 0,
    "node_rss_mb": 250.0,
    "offline_rss_mb": 400.0,
}


def _fmt(value: float | None, spec: str = ".3g") -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and value != value:
        return "nan"
    return format(value, spec)


def _met(ok: bool | None) -> str:
    return "-" if ok is None else ("yes" if ok else "NO")


def _floor_beside(floor: dict[str, Any]) -> str:
    """What a lockstep row says of its floor (``bench_lockstep``'s floor figures)."""
    return (
        f"; floor {floor['with_work']['rtf']:.0f}x with the work, "
        f"{floor['transport']['rtf']:.0f}x transport alone, this run"
    )


def _floor_row(section: str, what: str, f: dict[str, Any]) -> tuple[str, str, str, str, None]:
    """A lockstep floor's row (``tools.lockstep_floor.measure_floor``'s figures ``f``)."""
    ok = "" if f["all_matched"] and f["all_recorded"] else ", NOT ALL MATCHED/RECORDED"
    return (
        section,
        f"{what}: ms/period p50 / mean",
        f"{f['ms_per_period_p50']:.2f} / {f['ms_per_period_mean']:.2f} ms "
        f"({f['rtf']:.0f}x, {f['periods']} periods{ok})",
        "",
        None,
    )


def table(results: dict[str, Any]) -> str:
    """The benchmark table (section, metric, value, target, met) of ``run``'s results."""
    rows: list[tuple[str, str, str, str, bool | None]] = []  # section, metric, value, target, met
    off = results.get("offline", {})
    ours, paper, off_lev = off.get("built_in"), off.get("paper_method"), off.get("leveling_off")
    if ours:
        rows.append(
            (
                "offline paper, pure rolling",
                f"in-loop wall (median of {ours['runs']})",
                f"{ours['loop_s']:.3f} s",
                "",
                None,
            )
        )
        rows.append(
            (
                "offline paper, pure rolling",
                "real-time factor",
                f"{ours['rtf']:.0f}x",
                "100x",
                ours["rtf"] >= TARGETS["offline_rtf"],
            )
        )
        rows.append(
            (
                "offline paper, pure rolling",
                "RHS evaluations / steps (rejected)",
                f"{ours['rhs_evaluations']} / {ours['steps']} ({ours['rejected_steps']})",
                "",
                None,
            )
        )
        rows.append(
            (
                "offline paper, pure rolling",
                "error vs reference: roll / spring force",
                f"{_fmt(ours.get('max_d_roll_rad'))} rad / {_fmt(ours.get('max_d_spring_N'))} N",
                "<= paper method",
                None
                if not paper
                else ours["max_d_roll_rad"] <= paper["max_d_roll_rad"]
                and ours["max_d_spring_N"] <= paper["max_d_spring_N"],
            )
        )
    if paper:
        rows.append(
            (
                "paper method",
                f"scipy RK45 1e-3/1e-4: wall (median of {paper['runs']})",
                f"{paper['loop_s']:.3f} s ({paper['rtf']:.1f}x)",
                "",
                None,
            )
        )
        rows.append(
            (
                "paper method",
                "RHS evaluations / steps (rejected)",
                f"{paper['rhs_evaluations']} / {paper['steps']} ({paper['rejected_steps']})",
                "",
                None,
            )
        )
        rows.append(
            (
                "paper method",
                "error vs reference: roll / spring force",
                f"{_fmt(paper.get('max_d_roll_rad'))} rad / {_fmt(paper.get('max_d_spring_N'))} N",
                "",
                None,
            )
        )
        if ours:
            speedup = paper["loop_s"] / ours["loop_s"]
            rows.append(
                (
                    "offline paper, pure rolling",
                    "speed-up over the paper method",
                    f"{speedup:.1f}x",
                    "5x",
                    speedup >= TARGETS["offline_speedup_vs_paper"],
                )
            )
    ref = off.get("reference")
    if ref:
        rows.append(
            (
                "reference",
                f"built-in rtol {ref['rtol']:g} atol {ref['atol']:g}",
                f"{ref['loop_s']:.3f} s, {ref['rhs_evaluations']} RHS",
                "",
                None,
            )
        )
    if off.get("reference_check"):
        chk = off["reference_check"]
        rows.append(
            (
                "reference",
                "vs scipy DOP853 rtol 1e-10: roll / spring",
                f"{_fmt(chk['max_d_roll_rad'])} rad / {_fmt(chk['max_d_spring_N'])} N",
                "",
                None,
            )
        )
    for key, what in (
        ("other_contact", "leveling on"),
        ("other_contact_leveling_off", "leveling off"),
    ):
        other = off.get(key)
        if other:
            rows.append(
                (
                    f"offline {other['label']} contact",
                    f"{what}: in-loop wall / rtf",
                    f"{other['loop_s']:.3f} s / {other['rtf']:.0f}x",
                    "100x" if what == "leveling on" else "",
                    other["rtf"] >= TARGETS["offline_rtf"] if what == "leveling on" else None,
                )
            )
    if off_lev:
        rows.append(
            (
                "offline paper, pure rolling, leveling off",
                "in-loop wall / real-time factor",
                f"{off_lev['loop_s']:.3f} s / {off_lev['rtf']:.0f}x",
                "",
                None,
            )
        )
        rows.append(
            (
                "offline paper, pure rolling, leveling off",
                "RHS evaluations / steps (rejected)",
                f"{off_lev['rhs_evaluations']} / {off_lev['steps']} ({off_lev['rejected_steps']})",
                "",
                None,
            )
        )
    st = results.get("startup")
    if st:
        rows.append(
            (
                "start-up",
                "imports+scenario / model / integrator load / trajectory",
                f"{st['imports_and_scenario_s']:.2f} / {st['model_build_s']:.2f} / "
                f"{st['integrator_load_s']:.2f} / {st['trajectory_s']:.2f} s",
                "",
                None,
            )
        )
    if results.get("codegen_cold_s") is not None:
        rows.append(
            (
                "start-up",
                "generate + compile step library (cold cache, once)",
                f"{_fmt(results['codegen_cold_s'], '.1f')} s",
                "",
                None,
            )
        )
    rows.extend(offline_loop_rows(results.get("offline_loop", [])))
    bag = results.get("offline_bag")
    if bag:
        rows.append(
            (
                "offline with bag",
                "in-loop wall / real-time factor",
                f"{bag['loop_s']:.3f} s / {bag['rtf']:.0f}x",
                "",
                None,
            )
        )
        rows.append(
            (
                "offline with bag",
                "bag size / write rate",
                f"{bag['bag_bytes'] / 1e6:.2f} MB / {bag['write_rate_MB_s']:.1f} MB/s, "
                f"{bag['write_rate_msg_s']:.0f} msg/s",
                "",
                None,
            )
        )
        rows.append(
            (
                "offline with bag",
                "peak RSS of the process",
                f"{bag['peak_rss_mb']:.0f} MB",
                "400 MB",
                bag["peak_rss_mb"] <= TARGETS["offline_rss_mb"],
            )
        )
    lock = results.get("lockstep")
    floor = results.get("lockstep_floor")
    if lock:
        rtf = statistics.median(r["rtf"] for r in lock)
        beside = _floor_beside(floor) if floor else ""
        rows.append(
            (
                "lockstep graph",
                f"loop real-time factor (median of {len(lock)}{beside})",
                f"{rtf:.1f}x",
                f"{TARGETS['lockstep_rtf']:.0f}x",
                rtf >= TARGETS["lockstep_rtf"],
            )
        )
        p50 = statistics.median(r["round_trip_p50_ms"] for r in lock)
        p99 = statistics.median(r["round_trip_p99_ms"] for r in lock)
        rows.append(
            (
                "lockstep graph",
                "round trip per period p50 / p99",
                f"{p50:.2f} / {p99:.2f} ms",
                "",
                None,
            )
        )
        rows.append(
            (
                "lockstep graph",
                "wall incl. start-up / bag size",
                f"{lock[0]['total_wall_s']:.1f} s / {lock[0]['bag_bytes'] / 1e6:.2f} MB",
                "",
                None,
            )
        )
    if floor and lock:
        loaded_rtf = floor["with_work"]["rtf"]
        share = statistics.median(r["rtf"] for r in lock) / loaded_rtf
        rows.append(
            (
                "lockstep graph",
                f"loop against its floor with the in-process work ({loaded_rtf:.0f}x, this run)",
                f"{share:.2f} of the floor",
                f"{TARGETS['lockstep_of_floor']:g}",
                share >= TARGETS["lockstep_of_floor"],
            )
        )
    can = results.get("can_lockstep")
    can_floor = results.get("can_lockstep_floor")
    if can:
        rtf = statistics.median(r["rtf"] for r in can)
        beside = _floor_beside(can_floor) if can_floor else "; no CAN floor measured"
        rows.append(
            (
                "CAN lockstep graph",
                f"loop real-time factor (median of {len(can)}{beside})",
                f"{rtf:.1f}x",
                f"{TARGETS['can_lockstep_rtf']:.0f}x",
                rtf >= TARGETS["can_lockstep_rtf"],
            )
        )
    if can_floor:
        for what, f in (
            (
                "CAN floor: transport alone (loopback bus + Fast DDS to the recorder)",
                can_floor["transport"],
            ),
            ("CAN floor: + the same in-process work", can_floor["with_work"]),
        ):
            rows.append(_floor_row("CAN lockstep graph", what, f))
    if floor:
        work, bare, loaded = floor["work"], floor["transport"], floor["with_work"]
        for what, f in (
            ("floor: transport alone (rclpy + Fast DDS)", bare),
            (
                f"floor: + in-process work (plant {1e6 * work['plant_s']:.0f} us"
                + (
                    f" of which the sample's messages {1e6 * work['messages_s']:.0f} us"
                    if "messages_s" in work
                    else ""
                )
                + f", law {1e6 * work['law_s']:.0f} us per period)",
                loaded,
            ),
        ):
            rows.append(_floor_row("lockstep graph", what, f))
    rt = results.get("realtime")
    if rt:
        r = rt["realtime"]
        rows.append(
            (
                "realtime graph",
                f"{rt['simulated_s']:.0f} s run (leveling "
                f"{'on' if rt['leveling'] else 'off'}): periods / missed / late",
                f"{r['periods']:.0f} / {r['missed']:.0f} / {r['late']:.0f}",
                "0 missed",
                r["missed"] <= TARGETS["realtime_missed"],
            )
        )
        rows.append(
            (
                "realtime graph",
                "period jitter p50 / p99 / max",
                f"{r['jitter_p50_ms']:.2f} / {r['jitter_p99_ms']:.2f}"
                f" / {r['jitter_max_ms']:.2f} ms",
                f"p99 {TARGETS['realtime_jitter_p99_ms']:g} ms",
                r["jitter_p99_ms"] <= TARGETS["realtime_jitter_p99_ms"],
            )
        )
        floor = rt.get("machine_floor")
        if floor:
            rows.append(
                (
                    "realtime graph",
                    "machine floor: idle FIFO-90 thread's wake-up lag p50 / p99 / max",
                    f"{floor['lag_p50_ms']:.2f} / {floor['lag_p99_ms']:.2f}"
                    f" / {floor['lag_max_ms']:.2f} ms ({floor['late_1ms_pct']:.1f} % > 1 ms)",
                    "",
                    None,
                )
            )
        rows.append(
            (
                "realtime graph",
                "sensor-to-setpoint latency p50 / p99 / max",
                f"{r['latency_p50_ms']:.2f} / {r['latency_p99_ms']:.2f} / "
                f"{r['latency_max_ms']:.2f} ms",
                f"p99 {TARGETS['realtime_latency_p99_ms']:g} ms",
                r["latency_p99_ms"] <= TARGETS["realtime_latency_p99_ms"],
            )
        )
    graphs = (lock or []) + ([rt] if rt else [])
    if graphs:
        peaks: dict[str, float] = {}
        for g in graphs:
            for k, v in g["peak_rss_mb"].items():
                peaks[k] = max(peaks.get(k, 0.0), v)
        for k in sorted(peaks):
            rows.append(
                ("peak RSS", k, f"{peaks[k]:.0f} MB", "250 MB", peaks[k] <= TARGETS["node_rss_mb"])
            )
    for row in results.get("track_length", []):
        rows.append(
            (
                "scaling: track",
                f"{row['track_m']:.0f} m ({row['simulated_s']:.1f} s), leveling off",
                f"loop {row['loop_s']:.3f} s ({1e3 * row['loop_per_simulated_s']:.1f} ms/s), "
                f"start-up {row['startup_s']:.2f} s",
                "",
                None,
            )
        )
    sw = results.get("study")
    if sw and "variants_per_s" in sw:
        two = sw["two_workers"]
        rows.append(
            (
                "study",
                f"{sw['variants']} variants, 2 local workers: load + cluster + variants + close",
                f"{sw['variants_per_s']:.1f} variants/s ({two['wall_s']:.1f} s); floor "
                f"{sw['floor_variants_per_s']:.1f} variants/s (its simulations alone, "
                f"{two['simulate_s']:.1f} s over 2 workers)",
                f">= {TARGETS['study_variants_per_s']:g} variants/s",
                sw["variants_per_s"] >= TARGETS["study_variants_per_s"],
            )
        )
        rows.append(
            (
                "study",
                "then its results.csv, report.md, figures",
                f"{two['outputs_s']:.1f} s",
                "",
                None,
            )
        )
    laws = results.get("laws")
    if laws:
        rows.append(
            (
                "study: make laws",
                f"{laws['variants']} variants, 2 local workers, extrapolated from 1 in "
                f"{laws['stride']} ({laws['timed_variants']} run)",
                f"{laws['estimate_s']:.0f} s; floor {laws['floor_s']:.0f} s (the simulations "
                "alone over 2 workers)",
                f"<= {TARGETS['laws_s']:g} s",
                laws["estimate_s"] <= TARGETS["laws_s"],
            )
        )
    if sw:
        rows.append(
            (
                "scaling: study",
                f"{sw['variants']} variants, 1 / 2 local Dask workers",
                f"{sw['one_worker_s']:.2f} / {sw['two_workers_s']:.2f} s, speed-up "
                f"{sw['speedup']:.2f}x",
                f">= {TARGETS['study_speedup_2']:g}x",
                sw["speedup"] >= TARGETS["study_speedup_2"],
            )
        )
        rows.append(
            (
                "scaling: study",
                "overhead per variant (1 worker vs in-process)",
                f"{sw['overhead_per_variant_s']:.2f} s (variant "
                f"{sw['variant_in_process_s']:.2f} s in-process)",
                "",
                None,
            )
        )
        if "tasks_speedup" in sw:
            start1, start2 = sw["cluster_start_s"]
            close1, close2 = sw["cluster_close_s"]
            rows.append(
                (
                    "scaling: study",
                    "serial parts: cluster start / close (1 / 2 workers)",
                    f"{start1:.2f} / {start2:.2f} s, {close1:.2f} / {close2:.2f} s",
                    "",
                    None,
                )
            )
            rows.append(
                (
                    "scaling: study",
                    "variants' phase alone: 1 / 2 workers, overhead per variant",
                    f"{sw['tasks_one_worker_s']:.2f} / {sw['tasks_two_workers_s']:.2f} s, "
                    f"{sw['tasks_speedup']:.2f}x, {sw['task_overhead_per_variant_s']:.2f} s",
                    "",
                    None,
                )
            )
        rows.append(
            (
                "scaling: study",
                "machine now: 2 CPU loops at once vs 1",
                f"{sw['machine_parallel_speedup']:.2f}x (the ceiling of the speed-up)",
                "",
                None,
            )
        )
    header = ("section", "metric", "value", "target", "met")
    widths = [max(len(str(r[i])) for r in [*rows, header]) for i in range(4)]
    lines = [
        "  ".join(str(h).ljust(w) for h, w in zip(header[:4], widths)) + "  met",
        "  ".join("-" * w for w in widths) + "  ---",
    ]
    for r in rows:
        lines.append("  ".join(str(v).ljust(w) for v, w in zip(r[:4], widths)) + "  " + _met(r[4]))
    return "\n".join(lines)
