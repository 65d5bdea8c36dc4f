"""The figures of ``docs/reproduction.md``: the unbalance study against the source, and what sets the validation
band's reduction (one parameter at a time)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from carbody_monitor.plots.figures import _pyplot, _save


def reproduction_figures(cfg: Any, rep: Any, out: Path) -> list[Path]:
    """The figures of ``docs/reproduction.md``: the unbalance study and the band sensitivity."""
    doc = rep.to_json()
    return [_unbalance_figure(cfg, doc, out), _sensitivity_figure(cfg, doc, out)]


def _unbalance_figure(cfg: Any, doc: dict[str, Any], out: Path) -> Path:
    from carbody_monitor.studies.reproduction import line_per_gm_curves

    plt = _pyplot()
    un = doc["unbalance"]
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4.2))
    u = un["this_config"]["unbalance_gm"]
    a0.plot(u, un["this_config"]["published_total"], "ks-", label="source")
    a0.plot(u, un["kelvin_voigt_2m"]["model_total"], "o--", label="model: Kelvin-Voigt, track to 2 m")
    a0.plot(u, un["this_config"]["model_total"], "o-", label="model: this config")
    a0.set_xlabel("unbalance (g·m)")
    a0.set_ylabel("centre RMS at 300 km/h (m/s²)")
    a0.set_ylim(bottom=0)
    a0.set_title("unbalance study: 6 Hz mount, 1 m from the centre")
    a0.legend(fontsize=8)
    f, curves = line_per_gm_curves(cfg)
    for name, a in curves.items():
        a1.semilogy(f, a, label=f"model, {name}")
    a1.axhline(un["this_config"]["published_per_gm"], color="k", ls=":", label="implied by the source")
    a1.axvline(un["this_config"]["rotor_hz"], color="grey", lw=0.8)
    a1.set_xlabel("rotor frequency (Hz)")
    a1.set_ylabel("centre line RMS per g·m (m/s²)")
    a1.set_title("what 1 g·m can put on the centre")
    a1.legend(fontsize=8)
    for ax in (a0, a1):
        ax.grid(True, alpha=0.3)
    return _save(fig, out / "reproduction_unbalance.png")


PANELS = (
    ("series stiffness (N/m)", "series stiffness per bogie/axle (N/m)", True),
    ("track level (RMS factor)", "track level (RMS factor)", False),
    ("unbalance (g*m)", "unbalance (g·m)", False),
    ("mount damping ratio", "mount damping ratio", False),
)


def _sensitivity_figure(cfg: Any, doc: dict[str, Any], out: Path) -> Path:
    plt = _pyplot()
    rows = doc["sensitivity"]
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    for ax, (key, xlabel, logx) in zip(axes.flat, PANELS, strict=False):
        _parameter_panel(ax, rows, key, xlabel, logx)
    _speed_panel(axes.flat[4], rows)
    _track_panel(axes.flat[5], cfg)
    fig.suptitle("validation case: what sets the 35–40 Hz band reduction (one parameter at a time)")
    return _save(fig, out / "reproduction_sensitivity.png")


def _parameter_panel(ax: Any, rows: list[dict[str, Any]], key: str, xlabel: str, logx: bool) -> None:
    sel = [r for r in rows if r["parameter"] == key and r["value"] != "rigid"]
    x = [float(r["value"]) for r in sel]
    ax.plot(x, [r["reduction_percent"] for r in sel], "o-", label="35–40 Hz band")
    ax.plot(x, [r["line_isolation_percent"] for r in sel], "k--", label="1× line")
    rigid = [r for r in rows if r["parameter"] == key and r["value"] == "rigid"]
    if rigid:
        ax.axhline(rigid[0]["reduction_percent"], color="C3", ls=":", label="band, rigid (Kelvin-Voigt)")
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("reduction 12.3 → 7.1 Hz (%)")
    ax.set_ylim(0, 100)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)


def _speed_panel(ax: Any, rows: list[dict[str, Any]]) -> None:
    for key, style in (("speed (km/h), this config", "o-"), ("speed (km/h), Kelvin-Voigt, 2 m", "s--")):
        sel = [r for r in rows if r["parameter"] == key]
        ax.plot([float(r["value"]) for r in sel], [r["reduction_percent"] for r in sel], style,
                label=key.split(", ", 1)[1])
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel("35–40 Hz band reduction (%)")
    ax.set_ylim(0, 100)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)


def _track_panel(ax: Any, cfg: Any) -> None:
    from carbody_monitor.model.assembly import assemble, carbody
    from carbody_monitor.model.frf import track_frf
    from carbody_monitor.model.track import temporal_psd
    from carbody_monitor.studies.parameter_studies import KMH, validation_items
    from carbody_monitor.studies.reproduction import fidelity_off

    fr = np.linspace(20.0, 60.0, 801)
    v = cfg.studies.validation_speed_kmh * KMH
    initial = validation_items(cfg)[0]
    top = 0.0
    for label, c in (("Kelvin-Voigt, 2 m", fidelity_off(cfg)), ("this config", cfg)):
        h = track_frf(assemble(c.vehicle, [initial]), [carbody(initial.x_m)], fr, v)[0]
        psd = np.abs(h) ** 2 * temporal_psd(c.track, fr, v)
        top = max(top, float(psd.max()))
        ax.semilogy(fr, psd, label=label)
    ax.set_ylim(top * 1e-6, top * 3)
    ax.axvspan(35, 40, color="grey", alpha=0.15)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("floor PSD from the track ((m/s²)²/Hz)")
    ax.set_title("initial mount, 300 km/h", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
