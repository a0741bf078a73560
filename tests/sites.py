"""Made-up site files for the tests (a record CSV and its TOML, as kite_env.flow.site reads them)."""


def write_site(tmp_path, times, heights, speed, direction=30.0, water=100.0, name="s"):
    """``name.csv`` and ``name.toml`` in ``tmp_path``: ``speed(i, j)`` (m/s) and ``direction`` (deg,
    a number or ``direction(i, j)``) at time ``times[i]`` and height ``heights[j]``; the TOML's path."""
    rows = ["time_s,height_m,speed_m_s,direction_deg"]
    for i, t in enumerate(times):
        for j, h in enumerate(heights):
            towards = direction(i, j) if callable(direction) else direction
            rows.append(f"{t},{h},{speed(i, j)},{towards}")
    (tmp_path / f"{name}.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / f"{name}.toml").write_text(f'provenance = "made up for a test"\nwater_depth_m = {water}\n'
                                           f'table = "{name}.csv"\n')
    return tmp_path / f"{name}.toml"
