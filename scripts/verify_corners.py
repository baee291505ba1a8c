#!/usr/bin/python3
"""Lone trips on rings built at the corners of the envelope (make verify-corners).

Usage:
    PYTHONPATH=build/python /usr/bin/python3 scripts/verify_corners.py
        [--rings A B ...] [--speeds v*,2] [--out DIR]

The generator (make verify-geometries, the lone-trip tests of make test) draws
roundabouts from inside the envelope (docs/envelope.md); this script builds them
at its corners: the smallest and the largest inner radius, the thinnest and the
widest ring, 3 to 16 evenly spaced branches, 3 m and 15 m halves and mixes of
them. On each ring every OD is driven by a lone vehicle from three lateral
positions drawn in its release range (simulation seeds 1, 2 and 3, the release
lateral drawn at random), at each release speed of --speeds ("v*": the desired
speed), and held to the whole bar: every hard count and every soft count of the
audit 0 (collisions, off-road, wrong-way, wrong exits, unfinished, numerical
issues; corridor steps, orientation beyond Theta, missed exits).

Prints one row per ring and speed: trips, failing trips, the counts that failed
them, the deepest off-road excursion, and the first failing trips. Writes
DIR/corners.csv (ring, r_in_m, r_out_m, branches, entry_widths_m, exit_widths_m,
speed, trips, failing, worst_offroad_m, counts) and DIR/table.txt (default
runs/verify-corners).

Exit status: 0 when every trip meets the bar, 1 when one does not.
"""
import argparse
import csv
import itertools
import os
import sys

import lanefree

# name: (R_in m, R_out m, branches, entry half widths m, exit half widths m); a
# list of widths is repeated round the ring, branch k taking entry k mod len
RINGS = {
    'A': (15.0, 27.0, 3, [3.0], [3.0]),
    'B': (15.0, 27.0, 3, [15.0], [15.0]),
    'C': (15.0, 27.0, 8, [3.0], [3.0]),
    'I': (15.0, 27.0, 4, [15.0], [3.0]),
    'J': (15.0, 27.0, 5, [15.0, 3.0], [3.0, 15.0]),
    'M': (15.0, 27.0, 16, [3.0], [3.0]),
    'D': (15.0, 65.0, 3, [3.0], [3.0]),
    'E': (15.0, 65.0, 12, [3.0], [15.0]),
    'K': (15.0, 65.0, 16, [3.0], [3.0]),
    'Q': (15.0, 65.0, 6, [3.0, 15.0, 7.0], [15.0, 3.0, 5.0]),
    'O': (80.0, 130.0, 7, [3.0], [15.0]),
    'P': (80.0, 92.0, 10, [15.0], [3.0]),
    'F': (150.0, 162.0, 16, [3.0], [3.0]),
    'G': (150.0, 162.0, 16, [15.0], [15.0]),
    'N': (150.0, 162.0, 3, [15.0], [15.0]),
    'H': (150.0, 200.0, 16, [15.0], [3.0]),
    'L': (150.0, 200.0, 3, [3.0], [3.0]),
}
BRANCH_LENGTH = 40.0  # m
LATERAL_SEEDS = (1, 2, 3)
TRIP_LIMIT = 600.0  # s of simulated time a lone trip may take


def ring_toml(name, r_in, r_out, n, entry, exit_):
    text = f'name = "corner-{name}"\n\n[geometry]\ninner_radius = {r_in}\nouter_radius = {r_out}\n'
    for k in range(n):
        text += (f'\n[[geometry.branches]]\nname = "B{k}"\nangle_deg = {360.0 * k / n}\n'
                 f'entry_width = {entry[k % len(entry)]}\nexit_width = {exit_[k % len(exit_)]}\n'
                 f'length = {BRANCH_LENGTH}\n')
    return text


def drive(text, origin, destination, seed, speed):
    """One lone trip; returns its audit."""
    trip = f'\n[[demand.vehicles]]\nrelease_time = 0.0\norigin = {origin}\ndestination = {destination}\n'
    if speed is not None:
        trip += f'speed = {speed}\n'
    sc = lanefree.parse(text + trip, {'simulation.duration': TRIP_LIMIT, 'simulation.seed': seed},
                        name='corner.toml')
    sim = lanefree.Simulation(sc)
    while not sim.finished:
        sim.step(500)
    sim.finalize()
    return sim.audit()


def run_ring(name, speed):
    r_in, r_out, n, entry, exit_ = RINGS[name]
    text = ring_toml(name, r_in, r_out, n, entry, exit_)
    row = {'ring': name, 'r_in_m': r_in, 'r_out_m': r_out, 'branches': n,
           'entry_widths_m': ' '.join(str(w) for w in entry), 'exit_widths_m': ' '.join(str(w) for w in exit_),
           'speed': 'v*' if speed is None else speed, 'trips': 0, 'failing': 0, 'worst_offroad_m': 0.0}
    counts = {}
    first = []
    for o, d in itertools.product(range(n), range(n)):
        for seed in LATERAL_SEEDS:
            a = drive(text, o, d, seed, speed)
            row['trips'] += 1
            bad = {k: v for k, v in list(a['hard'].items()) + list(a['soft'].items()) if v}
            if not bad:
                continue
            row['failing'] += 1
            row['worst_offroad_m'] = max(row['worst_offroad_m'], a.get('max_offroad_depth_m', 0.0))
            for k in bad:
                counts[k] = counts.get(k, 0) + 1
            if len(first) < 3:
                first.append(f'{o}->{d} seed {seed} {bad}')
    row['counts'] = ' '.join(f'{k}:{v}' for k, v in sorted(counts.items()))
    return row, first


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--rings', nargs='+', default=list(RINGS), choices=list(RINGS))
    ap.add_argument('--speeds', default='v*,2', help='release speeds, comma-separated (v*: the desired speed)')
    ap.add_argument('--out', default='runs/verify-corners')
    args = ap.parse_args()
    speeds = []
    for s in args.speeds.split(','):
        s = s.strip()
        try:
            speeds.append(None if s == 'v*' else float(s))
        except ValueError:
            print(f'verify_corners.py: --speeds: expected "v*" or a speed in m/s, got "{s}"', file=sys.stderr)
            return 2
    rows = []
    lines = []
    for name in args.rings:
        for speed in speeds:
            row, first = run_ring(name, speed)
            rows.append(row)
            line = (f"{name}  R {row['r_in_m']:g}/{row['r_out_m']:g}  {row['branches']:2d} branches  "
                    f"entry {row['entry_widths_m']:>10}  exit {row['exit_widths_m']:>10}  speed {row['speed']!s:>3}  "
                    f"{row['failing']:4d}/{row['trips']:4d} failing  worst off-road {row['worst_offroad_m']:.3f} m  "
                    f"{row['counts']}")
            print(line, flush=True)
            for f in first:
                print('    ' + f, flush=True)
            lines.append(line)
    failing = sum(r['failing'] for r in rows)
    verdict = (f'{sum(r["trips"] for r in rows)} trips, {failing} failing the bar; rings failing: '
               + (' '.join(sorted({r['ring'] for r in rows if r['failing']})) or 'none'))
    print(verdict)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, 'corners.csv.tmp'), 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    os.replace(os.path.join(args.out, 'corners.csv.tmp'), os.path.join(args.out, 'corners.csv'))
    with open(os.path.join(args.out, 'table.txt.tmp'), 'w') as f:
        f.write('\n'.join(lines + [verdict]) + '\n')
    os.replace(os.path.join(args.out, 'table.txt.tmp'), os.path.join(args.out, 'table.txt'))
    return 0 if failing == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
