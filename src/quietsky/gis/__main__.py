"""``python -m quietsky.gis``: the projection's error over the built-in scenarios."""

from quietsky.gis.crs import projection_error


def main() -> None:
    """``python -m quietsky.gis``: the projection's error over the built-in scenarios."""
    from quietsky.network import load_network

    for name in ("south-austin", "lakeside"):
        e = projection_error(load_network(name))
        print(
            f"{name}: {e['links']} links: max rel {e['links_max_rel']:+.4%} "
            f"({e['links_max_rel_link']}, {e['links_max_rel_geodesic_m']:.0f} m), max abs "
            f"{e['links_max_abs_m']:+.2f} m ({e['links_max_abs_link']}, "
            f"{e['links_max_abs_geodesic_m']:.0f} m); "
            f"{e['pairs']} point pairs: max rel {e['pairs_max_rel']:+.4%}, max abs "
            f"{e['pairs_max_abs_m']:.2f} m; vs its own sphere {e['sphere_max_rel']:.1e}; "
            f"scale N-S {e['north_scale']:.5f}, E-W {e['east_scale']:.5f}; "
            f"within {e['max_from_centre_m'] / 1e3:.1f} km of the centre"
        )


main()
