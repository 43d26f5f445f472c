"""PNG plot of an envelope spectrum with BPFO/BPFI/BSF/FTF cursors (matplotlib, Agg)."""

from __future__ import annotations

import io

from service.spectra.compute import FAMILY_KEYS, SpectrumView

# One colour per cursor family (matplotlib's tab10, colour-blind friendly order).
_COLOURS = {"bpfo": "tab:red", "bpfi": "tab:blue", "bsf": "tab:green", "ftf": "tab:purple"}


def render_png(view: SpectrumView, *, title: str) -> bytes:
    """The spectrum as a PNG image (no pyplot: a Figure per call is thread-safe)."""
    # imported here: matplotlib costs ~40 MiB of RSS, and only this route needs it
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 4.5), dpi=100)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot(1, 1, 1)
    axes.plot(view.frequency_hz, view.amplitude, color="0.2", linewidth=0.8, label="SES")
    for family, _key in FAMILY_KEYS:
        lines = [m for m in view.markers if m.family == family]
        for i, marker in enumerate(lines):
            axes.axvline(
                marker.frequency_hz,
                color=_COLOURS[family],
                linestyle="--" if marker.harmonic > 1 else "-",
                linewidth=0.9,
                alpha=0.8,
                label=f"{family.upper()} x{len(lines)}" if i == 0 else None,
            )
    axes.set_xlim(0.0, view.max_hz)
    axes.set_xlabel("cyclic frequency (Hz)")
    axes.set_ylabel("squared envelope amplitude")
    lo, hi = view.band_hz
    axes.set_title(f"{title}  band {lo:.0f}-{hi:.0f} Hz")
    axes.grid(True, alpha=0.3)
    axes.legend(loc="upper right", fontsize="small")
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()
