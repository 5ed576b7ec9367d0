"""Plain-text tables for the command line: tracking metrics, the reference line, consensus."""

from __future__ import annotations

from collections.abc import Sequence

from swingleg_pin.results import ConsensusSummary, Summary, TrackingSummary


def format_table(rows: Sequence[Sequence[str]]) -> str:
    """Left-aligned columns, the first row as header with a rule under it."""
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def metrics_table(summaries: Sequence[TrackingSummary]) -> str:
    """A plain-text table of the main metrics of one or more runs."""
    rows = [
        (
            "run",
            "coordinate",
            "max err",
            "max err %",
            "max vel err %",
            "peak torque",
            "stop engaged (s)",
        )
    ]
    for s in summaries:
        label = f"case {s['case']} {s['leg']}" + ("" if s["impact_compensation"] else " no-comp")
        if s["mismatch"]:
            label += f" mismatch {100 * float(s['mismatch']):g}%"
        stop = s["stop"]
        engaged = "; ".join(f"{a:.3f}-{b:.3f}" for a, b in stop["activations_s"]) or "never"
        for j, (name, c) in enumerate(s["coordinates"].items()):
            unit = "N" if c["unit"] == "m" else "N m"
            rows.append(
                (
                    label if j == 0 else "",
                    name,
                    f"{c['max_error']:.2e} {c['unit']}",
                    _percent(c["max_error_percent_of_range"]),
                    _percent(c["max_velocity_error_percent_of_range"]),
                    f"{c['peak_torque']:.3g} {unit}",
                    engaged if j == 0 else "",
                )
            )
    return format_table(rows)


def _percent(value: float | None) -> str:
    return _number(value, ".2e")


def _number(value: float | None, spec: str) -> str:
    """``value`` formatted, or ``n/a`` for an undefined metric (None)."""
    return "n/a" if value is None else format(value, spec)


def reference_line(summary: TrackingSummary) -> str:
    """One line on how the reference follows its source (for the command line)."""
    ref = summary.get("reference") or {}
    if not isinstance(ref, dict) or "fit_residual_deg" not in ref:
        return f"reference: {ref.get('follow', 'cycle')} (shipped coefficients)"
    text = f"reference: follow {ref['follow']}"
    if ref.get("stride_source") == "coefficients":
        text += " (a fitted cycle, shipped as coefficients)"
    elif ref.get("strides_detected"):
        text += f", {ref['strides_detected']} stride(s) ({ref['stride_source']})"
        if ref.get("stride_s"):
            text += f" of {ref['stride_s']:.3f} s"
        if ref.get("stride_sd_s"):
            text += f" +- {ref['stride_sd_s']:.3f} s"
    residual = ref["fit_residual_deg"]
    parts = [f"{k} {v['rms']:.2f} (max {v['max']:.2f})" for k, v in residual.items()]
    text += "; fit residual RMS deg: " + ", ".join(parts)
    if ref.get("between_stride_sd_deg"):
        sd = ", ".join(f"{k} {v:.2f}" for k, v in ref["between_stride_sd_deg"].items())
        text += f"; between-stride SD deg: {sd}"
    return text


def consensus_table(summaries: Sequence[ConsensusSummary | Summary]) -> str:
    """Plain-text metrics of consensus runs, one row per agent."""
    rows = [
        (
            "run",
            "agent",
            "max err",
            "RMS err",
            "err after 1 s",
            "settle 2 % (s)",
            "ss err",
            "peak torque",
        )
    ]
    for s in summaries:
        label = (
            f"{s['leg']} {s['scenario']} {s['mode']} {s['graph']} a={s['alpha']:g} b={s['beta']:g}"
        )
        after = s.get("max_error_after_1s") or [float("nan")] * len(s["agents"])
        for i, name in enumerate(s["agents"]):
            step = (s.get("step") or {}).get(str(i), {})
            rows.append(
                (
                    label if i == 0 else "",
                    str(name),
                    f"{s['max_error'][i]:.3e}",
                    f"{s['rms_error'][i]:.3e}",
                    f"{after[i]:.3e}",
                    _number(step.get("settling_time_2pct_s"), ".3f") if step else "-",
                    f"{step['steady_state_error']:.2e}" if step else "-",
                    f"{s['peak_torque'][i]:.3g}",
                )
            )
    return format_table(rows)
