"""Figures of the README: `.venv/bin/python docs/make_figures.py` writes docs/crossing.png."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tire_enveloping.model import Model, fixed_axle_height, load_params, trapezoidal_cleat  # noqa: E402

HERE = Path(__file__).resolve().parent


def crossing_figure(out: Path) -> None:
    road = trapezoidal_cleat()
    x = np.arange(-0.25, 0.25, 2e-4)
    fig, ax = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True, gridspec_kw={"height_ratios": [3, 2, 1.3]})
    for load, color in ((3500, "tab:blue"), (5000, "tab:orange"), (6000, "tab:green")):
        p = load_params(HERE.parent / "config" / "thesis" / f"tire_a_{load}.yaml")
        r = Model(p, road).simulate(x, np.full_like(x, fixed_axle_height(load, p)))
        ax[0].plot(x * 1e3, r.fz, color=color, label=f"{load} N: with softening")
        ax[0].plot(x * 1e3, r.fz_symmetric, color=color, ls="--", lw=1, label=f"{load} N: symmetric (MF-Swift-like)")
        ax[1].plot(x * 1e3, r.plane.height * 1e3, color=color, label=f"{load} N")
        ax[2].step(x * 1e3, r.cycle_count, color=color, where="post")
    ax[1].fill_between(x * 1e3, road.height(x) * 1e3, color="0.8", label="road (cleat)")
    ax[0].set_ylabel("vertical force Fz [N]")
    ax[0].set_title("Tire A over the 10 mm trapezoidal cleat, fixed axle height (thesis Table 5.2 sets)")
    ax[0].legend(fontsize=7, ncol=3, loc="upper left")
    ax[1].set_ylabel("effective height w [mm]")
    ax[1].legend(fontsize=7, loc="upper left")
    ax[2].set_ylabel("cycle N_t")
    ax[2].set_xlabel("wheel-centre position x [mm] (cleat centre at 0)")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    crossing_figure(HERE / "crossing.png")
    print(f"wrote {HERE / 'crossing.png'}")
