"""The figures as a table and as a plot, the paper's beside them as anchors."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .benchmark import STATEMENT_KINDS

if TYPE_CHECKING:
    from .run import EvalResult

PAPER = {
    "fidelity": (0.82, 0.882),
    "g_mpjpe_m": (0.063, 0.08),
    "fid_g": {"source": 4.33, "ENG (diffusion)": 4.95, "ENG-SS": 5.25, "ENG-Interp (spline)": 8.05},
}
"""The paper's figures (Table 2 and the ablation of section 5.3.4), on its own data: Fidelity-Auto
0.82 (vs MDM sources) and 0.882 (vs MoMask), G-MPJPE 0.08 and 0.063 m, FID_g of AMASS sources and
of each engine against 1000 AMASS motions."""


def _f(x: float, digits: int = 3) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}"


def format_table(result: "EvalResult") -> str:
    """The figures as one plain-text table: a column for the sources and one per engine, and the
    paper's numbers (on its own data) beside them."""
    engines = list(result.engines.values())
    rows: list[tuple[str, str, list[str], str]] = []
    p = PAPER

    def row(label, source, per_engine, paper=""):
        rows.append((label, source, per_engine, paper))

    row("Fidelity-Auto (statement checks passed)", "", [f"{_f(s.fidelity)} ({s.checks_passed}/{s.checks_total})" for s in engines],
        f"{p['fidelity'][0]}-{p['fidelity'][1]}")
    row("  mean over pairs", "", [_f(s.fidelity_per_pair) for s in engines])
    row("  counting failed pairs as failed", "", [_f(s.fidelity_counting_failures) for s in engines])
    row("'Unchanged frames' check (pairs)", "", [f"{s.unchanged_passed}/{s.unchanged_total}" for s in engines])
    row("G-MPJPE source vs edited (m)", "", [_f(s.g_mpjpe, 4) for s in engines], f"{p['g_mpjpe_m'][0]}-{p['g_mpjpe_m'][1]}")
    row("  same-length pairs only", "", [f"{_f(s.g_mpjpe_same_length, 4)} ({s.completed - s.retimed_pairs})" for s in engines])
    fid_paper = p["fid_g"]
    row(f"FID_g vs {result.reference_count} real clips", _f(result.fid_g_source, 4), [_f(s.fid_g, 4) for s in engines],
        f"src {fid_paper['source']} / ENG {fid_paper['ENG (diffusion)']} / spline {fid_paper['ENG-Interp (spline)']}")
    if result.window_reference_count:  # what tells infills apart: the transitions' kinetics
        row("Transition windows: FID_k (speed, acceleration)", _f(result.window_fid_k_source, 2), [_f(s.window_fid_k, 2) for s in engines])
    row("Foot skate (fraction of contact steps)", _f(engines[0].foot_skate_source), [_f(s.foot_skate) for s in engines])
    row("Jerk (m/s^3)", _f(engines[0].jerk_source, 1), [_f(s.jerk, 1) for s in engines])
    if result.window_reference_count:
        row(f"Transition windows: FID_g vs {result.window_reference_count} real", _f(result.window_fid_g_source, 4),
            [_f(s.window_fid_g, 4) for s in engines])
        row("  changed stretches measured", "", [str(s.segments) for s in engines])
    row("Keyframe error (m, mean over IK targets)", "", [f"{_f(s.keyframe_error, 4)} ({s.keyframe_targets})" for s in engines])
    row("  mean over pairs with IK targets", "", [_f(s.keyframe_error_per_pair, 4) for s in engines])
    row("Failures (pairs that raised)", "", [f"{len(s.failures)}/{s.pairs}" for s in engines])
    row("Time in apply (s)", "", [f"{s.seconds:.1f}" for s in engines])
    for kind in STATEMENT_KINDS:
        row(f"  fidelity: {kind}", "", [_kind_cell(s.by_kind.get(kind, (0, 0))) for s in engines])

    head = ("metric", "sources", [s.name for s in engines], "paper (its own data)")
    table = [head] + rows
    w0 = max(len(r[0]) for r in table)
    w1 = max(len(r[1]) for r in table)
    we = [max(len(r[2][i]) for r in table) for i in range(len(engines))]
    lines = [f"Benchmark: {result.items} pairs ({', '.join(f'{n} {k}' for k, n in result.sources.items())}); "
             f"FID_g reference: {result.reference_count} real clips"]
    for k, (label, source, cells, paper) in enumerate(table):
        cells_text = "  ".join(c.rjust(w) for c, w in zip(cells, we))
        lines.append(f"{label.ljust(w0)}  {source.rjust(w1)}  {cells_text}  {paper}".rstrip())
        if k == 0:
            lines.append("-" * len(lines[-1]))
    return "\n".join(lines)


def _kind_cell(pt: tuple[int, int]) -> str:
    passed, total = pt
    return f"{passed}/{total}" if total else "-"


def plot_result(result: "EvalResult", path: str | Path) -> None:
    """Bars per metric and engine (sources beside them where they have a value), with the paper's
    numbers drawn as anchors, to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    engines = list(result.engines.values())
    names = [s.name for s in engines]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(3, 3, figsize=(14, 12))

    def bars(ax, labels, values, title, unit=""):
        vals = [v if v is not None and math.isfinite(v) else 0.0 for v in values]
        offset = 1 if labels[0] == "source" else 0  # an engine keeps its colour in every panel
        ax.bar(labels, vals, color=[("0.6" if i < offset else colours[(i - offset) % len(colours)]) for i in range(len(labels))])
        for i, v in enumerate(values):
            ax.text(i, vals[i], _f(v, 3), ha="center", va="bottom", fontsize=8)
        ax.set_title(title + (f" ({unit})" if unit else ""), fontsize=10)

    ax = axes[0, 0]
    bars(ax, names, [s.fidelity for s in engines], "Fidelity-Auto")
    ax.axhspan(*PAPER["fidelity"], color="0.85", zorder=0, label="paper 0.82-0.88")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, loc="lower right")

    ax = axes[0, 1]
    bars(ax, names, [s.g_mpjpe for s in engines], "G-MPJPE source vs edited", "m")
    ax.axhspan(*PAPER["g_mpjpe_m"], color="0.85", zorder=0, label="paper 0.063-0.08 m")
    ax.legend(fontsize=7, loc="upper right")

    ax = axes[0, 2]
    bars(ax, ["source"] + names, [result.fid_g_source] + [s.fid_g for s in engines], f"FID_g vs {result.reference_count} real clips")
    for (label, value), style in zip(((k, v) for k, v in PAPER["fid_g"].items() if k != "ENG-SS"), (":", "--", "-.")):
        ax.axhline(value, color="0.3", linestyle=style, linewidth=1, label=f"paper {label} {value} (AMASS)")
    ax.legend(fontsize=7, loc="upper left")

    ax = axes[1, 0]
    bars(ax, ["source"] + names, [engines[0].foot_skate_source] + [s.foot_skate for s in engines], "Foot skate", "fraction")

    ax = axes[1, 1]
    bars(ax, names, [s.keyframe_error_per_pair for s in engines], "Keyframe error, mean over pairs", "m")

    ax = axes[1, 2]
    width = 0.8 / max(len(engines), 1)
    x = np.arange(len(STATEMENT_KINDS))
    for i, s in enumerate(engines):
        frac = [s.by_kind[k][0] / s.by_kind[k][1] if s.by_kind.get(k, (0, 0))[1] else 0.0 for k in STATEMENT_KINDS]
        ax.bar(x + i * width, frac, width, label=s.name, color=colours[i % len(colours)])
    ax.set_xticks(x + width * (len(engines) - 1) / 2, STATEMENT_KINDS, fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_title("Fidelity by statement", fontsize=10)
    ax.legend(fontsize=7)

    ax = axes[2, 0]
    bars(ax, ["source"] + names, [engines[0].jerk_source] + [s.jerk for s in engines], "Jerk", "m/s^3")

    windows = f"changed stretches vs {result.window_reference_count} real windows"
    ax = axes[2, 1]
    bars(ax, ["source"] + names, [result.window_fid_g_source] + [s.window_fid_g for s in engines], f"Window FID_g, {windows}")

    ax = axes[2, 2]
    bars(ax, ["source"] + names, [result.window_fid_k_source] + [s.window_fid_k for s in engines], f"Window FID_k, {windows}")

    fig.suptitle(f"meojax edit benchmark: {result.items} pairs. Grey bands and lines: the paper's numbers on its own data "
                 "(AMASS / MDM / MoMask), anchors, not like-for-like", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)
