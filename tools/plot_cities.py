"""Draw three generated cities (docs/img/cities.png): population density, corridors and
vertiports sized by the population they serve. ``python tools/plot_cities.py``."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from quietsky.scenario.generate import CityParams, density, generate_city

CITIES = ((10, 1.0, 0), (50, 3.0, 0), (200, 10.0, 0))


def main() -> None:
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.2))
    for ax, (n, x, seed) in zip(axes, CITIES, strict=True):
        city = generate_city(CityParams(vertiports=n, traffic=x, seed=seed))
        r = city.params.radius_m
        g = np.linspace(-r, r, 300)
        gx, gy = np.meshgrid(g, g)
        d = density(gx, gy, city.centres)
        d[np.hypot(gx, gy) > r] = np.nan
        ax.imshow(np.log10(1 + d), extent=(-r / 1e3, r / 1e3, -r / 1e3, r / 1e3),
                  origin="lower", cmap="Greys", alpha=0.6)  # fmt: skip
        xy = city.xy_m / 1e3
        for a, b in city.edges:
            ax.plot(*xy[[a, b]].T, color="tab:blue", lw=0.8)
        size = 200 * city.population / city.population.max()
        ax.scatter(*xy.T, s=np.maximum(size, 4), color="tab:red", zorder=3)
        ax.set_title(
            f"{n} vertiports, traffic x{x:g}: {len(city.edges)} corridors, "
            f"{len(city.routes)} routes, {city.flights} flights",
            fontsize=9,
        )
        ax.set_xlabel("east, km")
        ax.set_aspect("equal")
    axes[0].set_ylabel("north, km")
    fig.suptitle("quietsky scenario generate --vertiports N --traffic X --seed 0", fontsize=10)
    fig.tight_layout()
    out = Path(__file__).resolve().parents[1] / "docs/img/cities.png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
