#!/usr/bin/python3
"""Plot a lanefree run in the style of Figs. 9-12 of Naderi et al.

Usage:
    /usr/bin/python3 scripts/figures.py RUN_DIR [--corridors] [--ids 1,2,3]
                                               [--max-vehicles N]

Reads from RUN_DIR:
    geometry.json     {"inner_radius", "outer_radius", "dt",
                       "vehicle": {"length", "width"},
                       "branches": [{"name", "angle_deg", "entry_width",
                                     "exit_width", "length"}, ...]}
    trajectories.csv  header starting with  t,id,x,y,theta,v,F,delta
                      (further columns, e.g. phase, are ignored); one row per
                      vehicle per step; x, y in m (rear-edge midpoint, origin at
                      the roundabout centre), theta rad, v m/s, F m/s^2,
                      delta rad.
    trips.csv         header starting with
                      id,origin,destination,release_time,exit_time,exit_branch
                      (exit fields empty for vehicles that did not exit).
    corridors.json    optional, only read with --corridors:
                      {"corridors": [{"origin": int, "destination": int,
                                      "inner": [[x, y], ...]}, ...]}

Writes into RUN_DIR (each atomically: temp file in RUN_DIR, then os.replace):
    paths.png, speed.png, acceleration.png, steering.png

The vehicles drawn are the same in all four figures: those of --ids, or else at
most --max-vehicles (default 200) ids chosen evenly from the sorted ids.

Bad input: one message on stderr naming the file, exit status 2, and no PNG is
written (all inputs are read and checked before anything is drawn).
"""

import argparse
import csv
import json
import math
import os
import sys
import tempfile
import warnings

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import PathPatch, Polygon  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402

TRAJ_COLUMNS = ["t", "id", "x", "y", "theta", "v", "F", "delta"]
TRIPS_COLUMNS = ["id", "origin", "destination", "release_time", "exit_time", "exit_branch"]
OUTPUTS = ["paths.png", "speed.png", "acceleration.png", "steering.png"]

DPI = 150
LEGEND_MAX = 25

ROAD_COLOUR = "#dcdcdc"
ISLAND_COLOUR = "#cfe0c3"
EDGE_COLOUR = "#4d4d4d"
MEDIAN_COLOUR = "#ffffff"

# tab10 without its grey, so that no vehicle is drawn in the road's colour.
SMALL_PALETTE = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#bcbd22", "#17becf",
]


class InputError(Exception):
    """Bad or missing input; the message names the file."""


def fail(msg):
    print(f"figures.py: error: {msg}", file=sys.stderr)
    sys.exit(2)


def note(msg):
    print(f"figures.py: note: {msg}", file=sys.stderr)


# --------------------------------------------------------------------------------------
# Input
# --------------------------------------------------------------------------------------


def _number(obj, key, where, positive=False, nonneg=False):
    if not isinstance(obj, dict) or key not in obj:
        raise InputError(f"{where}: missing key \"{key}\" (expected a number)")
    val = obj[key]
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise InputError(f"{where}: \"{key}\" must be a finite number, got {val!r}")
    if positive and val <= 0:
        raise InputError(f"{where}: \"{key}\" must be > 0, got {val!r}")
    if nonneg and val < 0:
        raise InputError(f"{where}: \"{key}\" must be >= 0, got {val!r}")
    return float(val)


def read_json(path, missing=None):
    """The parsed JSON of `path`; when the file is absent: None if `missing` is
    None, else an InputError saying what was expected there."""
    if not os.path.isfile(path):
        if missing is None:
            return None
        raise InputError(f"{path}: file not found (expected {missing})")
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{path}: not valid JSON ({e})") from None


def read_geometry(path):
    doc = read_json(path, "the run's road geometry as JSON")
    if not isinstance(doc, dict):
        raise InputError(f"{path}: expected a JSON object at the top level")
    geo = {
        "inner_radius": _number(doc, "inner_radius", path, positive=True),
        "outer_radius": _number(doc, "outer_radius", path, positive=True),
        "dt": _number(doc, "dt", path, positive=True),
    }
    if geo["outer_radius"] <= geo["inner_radius"]:
        raise InputError(f"{path}: expected outer_radius > inner_radius")
    veh = doc.get("vehicle")
    if not isinstance(veh, dict):
        raise InputError(f"{path}: missing object \"vehicle\" (expected {{\"length\", \"width\"}})")
    geo["vehicle"] = {
        "length": _number(veh, "length", f"{path}: vehicle", positive=True),
        "width": _number(veh, "width", f"{path}: vehicle", positive=True),
    }
    branches = doc.get("branches")
    if not isinstance(branches, list) or not branches:
        raise InputError(f"{path}: expected a non-empty array \"branches\"")
    geo["branches"] = []
    for i, b in enumerate(branches):
        where = f"{path}: branches[{i}]"
        if not isinstance(b, dict):
            raise InputError(f"{where}: expected an object")
        name = b.get("name")
        if not isinstance(name, str):
            raise InputError(f"{where}: missing string \"name\"")
        geo["branches"].append({
            "name": name,
            "angle_deg": _number(b, "angle_deg", where),
            "entry_width": _number(b, "entry_width", where, nonneg=True),
            "exit_width": _number(b, "exit_width", where, nonneg=True),
            "length": _number(b, "length", where, nonneg=True),
        })
    return geo


def _check_header(path, line, expected):
    fields = [c.strip() for c in line.lstrip("\ufeff").rstrip("\r\n").split(",")]
    if fields[: len(expected)] != expected:
        raise InputError(
            f"{path}: bad header {','.join(fields)!r}; expected it to begin with "
            f"{','.join(expected)!r}")


def read_trajectories(path):
    """Returns a float array with the 8 columns of TRAJ_COLUMNS, sorted by (id, t)."""
    if not os.path.isfile(path):
        raise InputError(
            f"{path}: file not found (expected CSV with header {','.join(TRAJ_COLUMNS)},...)")
    try:
        with open(path, encoding="utf-8") as f:
            header = f.readline()
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e})") from None
    if not header:
        raise InputError(f"{path}: empty file; expected header {','.join(TRAJ_COLUMNS)},...")
    _check_header(path, header, TRAJ_COLUMNS)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data"
            data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=range(len(TRAJ_COLUMNS)),
                              dtype=np.float64, ndmin=2, comments=None)
    except (ValueError, OSError) as e:
        raise InputError(f"{path}: bad data ({e}; data rows counted from 0 after the header); "
                         f"expected {len(TRAJ_COLUMNS)} numeric leading columns") from None
    if data.shape[0]:
        ids = data[:, 1]
        if not np.all(np.isfinite(ids)) or np.any(ids != np.round(ids)):
            raise InputError(f"{path}: column id must hold integers")
        if not np.all(np.isfinite(data[:, 0])):
            raise InputError(f"{path}: column t must hold finite numbers")
        order = np.lexsort((data[:, 0], data[:, 1]))
        data = data[order]
    return data


def read_trips(path):
    """Returns {id: {"origin": str, "destination": str}}."""
    if not os.path.isfile(path):
        raise InputError(
            f"{path}: file not found (expected CSV with header {','.join(TRIPS_COLUMNS)},...)")
    trips = {}
    try:
        with open(path, encoding="utf-8", newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise InputError(
                    f"{path}: empty file; expected header {','.join(TRIPS_COLUMNS)},...")
            _check_header(path, ",".join(header), TRIPS_COLUMNS)
            for row in reader:
                if not row or all(not c.strip() for c in row):
                    continue
                line = reader.line_num
                if len(row) < len(TRIPS_COLUMNS):
                    raise InputError(f"{path}: line {line}: expected at least "
                                     f"{len(TRIPS_COLUMNS)} fields, got {len(row)}")
                try:
                    vid = int(row[0])
                except ValueError:
                    raise InputError(
                        f"{path}: line {line}: id must be an integer, got {row[0]!r}") from None
                trips[vid] = {"origin": row[1].strip(), "destination": row[2].strip()}
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise InputError(f"{path}: cannot read ({e})") from None
    return trips


def read_corridors(path):
    """Returns {(origin, destination): Nx2 array} or None when the file is absent."""
    doc = read_json(path)
    if doc is None:
        return None
    expected = ('expected {"corridors": [{"origin": int, "destination": int, '
                '"inner": [[x, y], ...]}, ...]}')
    if not isinstance(doc, dict) or not isinstance(doc.get("corridors"), list):
        raise InputError(f"{path}: {expected}")
    out = {}
    for i, c in enumerate(doc["corridors"]):
        ok = (isinstance(c, dict)
              and isinstance(c.get("origin"), int) and not isinstance(c.get("origin"), bool)
              and isinstance(c.get("destination"), int)
              and not isinstance(c.get("destination"), bool)
              and isinstance(c.get("inner"), list))
        if ok:
            try:
                pts = np.asarray(c["inner"], dtype=np.float64)
            except (TypeError, ValueError):
                ok = False
            else:
                ok = pts.ndim == 2 and pts.shape[1] == 2 if pts.size else True
        if not ok:
            raise InputError(f"{path}: corridors[{i}]: {expected}")
        out[(c["origin"], c["destination"])] = pts.reshape(-1, 2)
    return out


# --------------------------------------------------------------------------------------
# Selection and colours
# --------------------------------------------------------------------------------------


def parse_ids(text):
    ids = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            ids.append(int(part))
        except ValueError:
            raise argparse.ArgumentTypeError(f"--ids: {part!r} is not an integer") from None
    if not ids:
        raise argparse.ArgumentTypeError("--ids: expected a comma-separated list of ids")
    return ids


def positive_int(text):
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return n


def choose_ids(all_ids, wanted, max_vehicles, traj_path):
    """all_ids: sorted unique ids present. Returns the ids to draw, sorted."""
    if wanted is not None:
        present = set(all_ids.tolist())
        missing = [i for i in wanted if i not in present]
        if missing:
            raise InputError(f"{traj_path}: no rows for the vehicle id(s) given with --ids: "
                             + ",".join(str(i) for i in missing))
        return sorted(set(wanted))
    n = len(all_ids)
    if n <= max_vehicles:
        return all_ids.tolist()
    idx = np.unique(np.round(np.linspace(0, n - 1, max_vehicles)).astype(np.int64))
    return all_ids[idx].tolist()


def colours(n):
    if n <= len(SMALL_PALETTE):
        return SMALL_PALETTE[:n]
    cmap = matplotlib.colormaps["turbo"]
    # Golden-ratio stepping so that neighbouring ids get clearly different colours.
    golden = (math.sqrt(5.0) - 1.0) / 2.0
    return [matplotlib.colors.to_hex(cmap(0.05 + 0.9 * ((k * golden) % 1.0))) for k in range(n)]


# --------------------------------------------------------------------------------------
# Drawing
# --------------------------------------------------------------------------------------


def _circle(r, n=720, reverse=False):
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    if reverse:
        a = a[::-1]
    return np.column_stack((r * np.cos(a), r * np.sin(a)))


def _outer_gaps(geo):
    """Angular intervals (rad, start<end, start in [0, 2pi)) where branches cut the outer circle."""
    r_out = geo["outer_radius"]
    gaps = []
    for b in geo["branches"]:
        phi = math.radians(b["angle_deg"])
        lo = phi - math.asin(min(b["exit_width"], r_out) / r_out)
        hi = phi + math.asin(min(b["entry_width"], r_out) / r_out)
        lo_mod = lo % (2 * math.pi)
        gaps.append((lo_mod, lo_mod + (hi - lo)))
    gaps.sort()
    merged = []
    for lo, hi in gaps:
        if merged and lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    # An interval running past 2pi may swallow the first ones.
    if len(merged) > 1:
        while len(merged) > 1 and merged[-1][1] - 2 * math.pi >= merged[0][0]:
            first = merged.pop(0)
            merged[-1][1] = max(merged[-1][1], first[1] + 2 * math.pi)
    return merged


def draw_road(ax, geo):
    r_in, r_out = geo["inner_radius"], geo["outer_radius"]

    # Ring: outer circle minus the island.
    outer = _circle(r_out)
    inner = _circle(r_in, reverse=True)
    verts = np.concatenate((outer, outer[:1], inner, inner[:1]))
    codes = ([MplPath.MOVETO] + [MplPath.LINETO] * (len(outer) - 1) + [MplPath.CLOSEPOLY]
             + [MplPath.MOVETO] + [MplPath.LINETO] * (len(inner) - 1) + [MplPath.CLOSEPOLY])
    ax.add_patch(PathPatch(MplPath(verts, codes), facecolor=ROAD_COLOUR, edgecolor="none",
                           zorder=1))

    extent = r_out
    names = []
    for b in geo["branches"]:
        phi = math.radians(b["angle_deg"])
        a = np.array([math.cos(phi), math.sin(phi)])
        n = np.array([-math.sin(phi), math.cos(phi)])
        end = r_out + b["length"]
        ew, xw = b["entry_width"], b["exit_width"]
        # The strip from the centre outwards; the island, drawn on top, hides the part inside it.
        strip = np.array([-xw * n, end * a - xw * n, end * a + ew * n, ew * n])
        ax.add_patch(Polygon(strip, closed=True, facecolor=ROAD_COLOUR, edgecolor="none",
                             zorder=1))
        # Side edges from the outer circle to the branch end.
        for lat in (ew, -xw):
            if abs(lat) < r_out:
                t0 = math.sqrt(r_out * r_out - lat * lat)
            else:
                t0 = 0.0
            if t0 < end:
                p0, p1 = t0 * a + lat * n, end * a + lat * n
                ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color=EDGE_COLOUR, lw=0.8, zorder=2,
                        solid_capstyle="butt")
        # Branch end.
        p0, p1 = end * a - xw * n, end * a + ew * n
        ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color=EDGE_COLOUR, lw=0.5, zorder=2)
        # Median between the exit half (p.n < 0) and the entry half (p.n > 0).
        if end > r_out:
            p0, p1 = r_out * a, end * a
            ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color=MEDIAN_COLOUR, lw=0.7,
                    linestyle=(0, (4, 3)), zorder=2)
        # Name at the branch end.
        label_at = (end + 0.04 * r_out) * a
        ha = "left" if a[0] > 0.3 else ("right" if a[0] < -0.3 else "center")
        va = "bottom" if a[1] > 0.3 else ("top" if a[1] < -0.3 else "center")
        names.append(ax.text(label_at[0], label_at[1], b["name"], ha=ha, va=va, fontsize=7,
                             color="#222222", zorder=6))
        extent = max(extent, end + 0.04 * r_out + math.hypot(ew, xw))

    # Outer boundary, interrupted where branches join.
    gaps = _outer_gaps(geo)
    if not gaps:
        arcs = [(0.0, 2 * math.pi)]
    else:
        arcs = []
        for k, (lo, hi) in enumerate(gaps):
            nxt = gaps[(k + 1) % len(gaps)][0] + (2 * math.pi if k + 1 == len(gaps) else 0.0)
            if nxt > hi:
                arcs.append((hi, nxt))
    for lo, hi in arcs:
        m = max(2, int(math.ceil((hi - lo) / math.radians(0.5))) + 1)
        ang = np.linspace(lo, hi, m)
        ax.plot(r_out * np.cos(ang), r_out * np.sin(ang), color=EDGE_COLOUR, lw=0.8, zorder=2)

    # Island on top of the strips.
    ax.add_patch(Polygon(_circle(r_in), closed=True, facecolor=ISLAND_COLOUR,
                         edgecolor=EDGE_COLOUR, lw=0.8, zorder=3))
    return extent, names


def fit_square_limits(ax, lim, texts):
    """Symmetric equal-aspect limits of at least lim that also hold the given texts."""
    renderer = ax.figure.canvas.get_renderer()
    for _ in range(6):
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.apply_aspect()
        to_data = ax.transData.inverted()
        need = lim
        for text in texts:
            corners = to_data.transform(text.get_window_extent(renderer).get_points())
            need = max(need, float(np.max(np.abs(corners))))
        if need <= lim:
            return
        lim = 1.02 * need


def split_by_id(data, ids):
    """data sorted by (id, t). Returns {id: rows}."""
    out = {}
    if not data.shape[0]:
        return out
    col = data[:, 1].astype(np.int64)
    for vid in ids:
        lo = np.searchsorted(col, vid, side="left")
        hi = np.searchsorted(col, vid, side="right")
        out[vid] = data[lo:hi]
    return out


def legend_label(vid, trips):
    trip = trips.get(vid)
    if trip and trip["origin"] and trip["destination"]:
        return f"{vid} ({trip['origin']}\u2192{trip['destination']})"
    return str(vid)


def _legend(ax, n):
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False,
              ncol=1 if n <= 13 else 2, handlelength=1.5, borderaxespad=0.0)


def _branch_index(value, geo):
    """Branch index of a trips.csv origin/destination: an integer index or a branch name."""
    try:
        return int(value)
    except ValueError:
        pass
    for k, b in enumerate(geo["branches"]):
        if b["name"] == value:
            return k
    return None


def figure_paths(geo, per_id, colour_of, trips, corridors, total, run_dir):
    fig, ax = plt.subplots(figsize=(8.0, 7.0))
    extent, names = draw_road(ax, geo)
    ids = list(per_id)
    labelled = len(ids) <= LEGEND_MAX

    if corridors is not None:
        drawn = set()
        missing = []
        for vid in ids:
            trip = trips.get(vid)
            if not trip:
                continue
            od = (_branch_index(trip["origin"], geo), _branch_index(trip["destination"], geo))
            if None in od or od in drawn:
                continue
            drawn.add(od)
            pts = corridors.get(od)
            if pts is None or len(pts) < 2:
                missing.append(f"{od[0]}->{od[1]}")
                continue
            ax.plot(pts[:, 0], pts[:, 1], color=colour_of[vid], lw=0.9,
                    linestyle=(0, (5, 2, 1, 2)), zorder=4)
        if missing:
            note(f"{os.path.join(run_dir, 'corridors.json')}: no inner boundary for OD "
                 + ", ".join(missing))

    for vid in ids:
        rows = per_id[vid]
        if not rows.shape[0]:
            continue
        ax.plot(rows[:, 2], rows[:, 3], color=colour_of[vid], lw=1.2, zorder=5,
                label=legend_label(vid, trips) if labelled else None)
        if labelled:
            ax.plot(rows[0, 2], rows[0, 3], "o", color=colour_of[vid], ms=2.5, zorder=5)
            ax.annotate(str(vid), (rows[0, 2], rows[0, 3]), xytext=(3, 3),
                        textcoords="offset points", fontsize=7, color=colour_of[vid],
                        fontweight="bold", zorder=7)
        x_ext = float(np.nanmax(np.abs(rows[:, 2:4]))) if np.any(np.isfinite(rows[:, 2:4])) else 0
        extent = max(extent, x_ext)

    ax.set_aspect("equal", adjustable="box")
    fit_square_limits(ax, 1.05 * extent, names)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(_title("Vehicle paths", len(ids), total))
    if labelled and ids:
        _legend(ax, len(ids))
    return fig


def _title(what, shown, total):
    if shown == total:
        return f"{what} ({total} vehicle{'s' if total != 1 else ''})"
    return f"{what} ({shown} of {total} vehicles)"


def figure_series(per_id, colour_of, trips, total, column, scale, ylabel, what):
    fig, ax = plt.subplots(figsize=(8.0, 4.5))
    ids = list(per_id)
    labelled = len(ids) <= LEGEND_MAX
    for vid in ids:
        rows = per_id[vid]
        if not rows.shape[0]:
            continue
        ax.plot(rows[:, 0], rows[:, column] * scale, color=colour_of[vid], lw=1.0,
                label=legend_label(vid, trips) if labelled else None)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(_title(what, len(ids), total))
    ax.grid(True, lw=0.4, color="#e0e0e0")
    if not ids:
        ax.text(0.5, 0.5, "no vehicles", transform=ax.transAxes, ha="center", va="center")
    if labelled and ids:
        _legend(ax, len(ids))
    return fig


# --------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------


def save_all(figs, run_dir):
    """Renders every figure to a temp file in run_dir, then renames them all into place."""
    temps = []
    try:
        for name, fig in figs:
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=run_dir)
            temps.append((tmp, name))
            with os.fdopen(fd, "wb") as f:
                fig.savefig(f, format="png", dpi=DPI, bbox_inches="tight", pad_inches=0.1,
                            metadata={"Software": None})
            plt.close(fig)
        for tmp, name in temps:
            os.chmod(tmp, 0o644)
            os.replace(tmp, os.path.join(run_dir, name))
        temps = []
    finally:
        for tmp, _ in temps:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="figures.py",
        description="Write paths.png, speed.png, acceleration.png and steering.png into RUN_DIR.")
    parser.add_argument("run_dir", metavar="RUN_DIR")
    parser.add_argument("--corridors", action="store_true",
                        help="draw the inner corridor boundaries of the drawn vehicles' ODs "
                             "(from RUN_DIR/corridors.json, if present)")
    parser.add_argument("--ids", type=parse_ids, default=None,
                        help="comma-separated vehicle ids to draw (default: all, up to "
                             "--max-vehicles)")
    parser.add_argument("--max-vehicles", type=positive_int, default=200,
                        help="draw at most N vehicles, chosen evenly by id (default 200)")
    args = parser.parse_args(argv)

    run_dir = args.run_dir
    if not os.path.isdir(run_dir):
        fail(f"{run_dir}: not a directory (expected a run directory with geometry.json, "
             "trajectories.csv and trips.csv)")
    try:
        geo = read_geometry(os.path.join(run_dir, "geometry.json"))
        traj_path = os.path.join(run_dir, "trajectories.csv")
        data = read_trajectories(traj_path)
        trips = read_trips(os.path.join(run_dir, "trips.csv"))
        corridors = None
        if args.corridors:
            cpath = os.path.join(run_dir, "corridors.json")
            corridors = read_corridors(cpath)
            if corridors is None:
                note(f"{cpath}: not present; drawing no corridors")
        all_ids = np.unique(data[:, 1].astype(np.int64)) if data.shape[0] else np.array([], int)
        ids = choose_ids(all_ids, args.ids, args.max_vehicles, traj_path)
    except InputError as e:
        fail(str(e))

    matplotlib.rcParams["agg.path.chunksize"] = 10000
    per_id = split_by_id(data, ids)
    cols = colours(len(ids))
    colour_of = {vid: cols[k] for k, vid in enumerate(ids)}
    total = len(all_ids)

    figs = [
        ("paths.png", figure_paths(geo, per_id, colour_of, trips, corridors, total, run_dir)),
        ("speed.png", figure_series(per_id, colour_of, trips, total, 5, 1.0, "v (m/s)",
                                    "Vehicle speeds")),
        ("acceleration.png", figure_series(per_id, colour_of, trips, total, 6, 1.0,
                                           "F (m/s$^2$)", "Vehicle accelerations")),
        ("steering.png", figure_series(per_id, colour_of, trips, total, 7, 180.0 / math.pi,
                                       "\u03b4 (deg)", "Vehicle steering angles")),
    ]
    try:
        save_all(figs, run_dir)
    except OSError as e:
        fail(f"{run_dir}: cannot write the PNGs ({e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
