#!/usr/bin/env python3
"""Second look at a paonav-validate measurements.csv (standard library only).

For each mode: MAD against the reference tracker (what paonav-validate
prints), MAD against the simulation's truth (the reference's own error
removed), MAD on the reorientations where the marker was seen by the lead
mode (like-for-like with marker-only, which shows nothing while hidden), and
the spread of the per-case mean error (a per-case constant such as the native
axis or the registration cannot average out over a case's reorientations).
Where the file has filter_error_deg / filter_sigma_deg (the estimate's R_C_A
against the truth, and the largest 1 sigma the filter claims), it prints
their ratio squared: a lower bound of the attitude NEES at the measurements
(e' P^-1 e >= |e|^2 / lambda_max). Its mean well above 3 means the filter is
overconfident in the study; below 3 it proves nothing.
With --pair A,B it bootstraps the cases (the errors of one case share its
draws, so the case is the unit) for the difference MAD(A) - MAD(B) on the
reorientations both have.

  tools/validate/analyse_measurements.py out/realistic/measurements.csv --pair mekf,marker-only
"""

import argparse
import csv
import random
import statistics
import sys
from collections import defaultdict


def load(path):
    rows = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            r["valid"] = r["valid"] == "1"
            r["optical"] = r["optical"] == "1"
            for k in list(r):
                if k.endswith("_deg"):
                    r[k] = float(r[k])
            rows.append(r)
    return rows


def mad(values):
    return sum(abs(v) for v in values) / len(values) if values else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv")
    ap.add_argument("--pair", action="append", default=[], help="A,B: bootstrap MAD(A) - MAD(B) over cases")
    ap.add_argument("--boot", type=int, default=4000)
    a = ap.parse_args()
    rows = load(a.csv)
    modes = list(dict.fromkeys(r["mode"] for r in rows))
    # Seen: the marker-only mode had a fix (its valid flag is "optical" there).
    seen = {(r["case"], r["reorientation"]) for r in rows if r["mode"] == "marker-only" and r["valid"]}
    have_marker = any(r["mode"] == "marker-only" for r in rows)
    hdr = f"{'mode':<28} {'N':>4} | {'vs ref inc':>10} {'ant':>6} | {'vs truth inc':>12} {'ant':>6} | " \
          f"{'seen N':>6} {'inc':>6} {'ant':>6} | {'case-mean sd inc':>16} {'ant':>6}"
    print(hdr)
    for m in modes:
        v = [r for r in rows if r["mode"] == m and r["valid"]]
        ei = [r["error_inclination_deg"] for r in v]
        ea = [r["error_anteversion_deg"] for r in v]
        ti = [r["measured_inclination_deg"] - r["truth_inclination_deg"] for r in v]
        ta = [r["measured_anteversion_deg"] - r["truth_anteversion_deg"] for r in v]
        s = [r for r in v if (r["case"], r["reorientation"]) in seen] if have_marker else []
        per_case = defaultdict(lambda: ([], []))
        for r in v:
            per_case[r["case"]][0].append(r["error_inclination_deg"])
            per_case[r["case"]][1].append(r["error_anteversion_deg"])
        cmi = [statistics.mean(x[0]) for x in per_case.values()]
        cma = [statistics.mean(x[1]) for x in per_case.values()]
        sdi = statistics.pstdev(cmi) if len(cmi) > 1 else float("nan")
        sda = statistics.pstdev(cma) if len(cma) > 1 else float("nan")
        print(f"{m:<28} {len(v):>4} | {mad(ei):>10.3f} {mad(ea):>6.3f} | {mad(ti):>12.3f} {mad(ta):>6.3f} | "
              f"{len(s):>6} {mad([r['error_inclination_deg'] for r in s]):>6.3f} "
              f"{mad([r['error_anteversion_deg'] for r in s]):>6.3f} | {sdi:>16.3f} {sda:>6.3f}")
    if rows and "filter_sigma_deg" in rows[0]:
        print("NEES lower bound at the measurements ((|error| / largest sigma)^2; chi-square 3 dof: mean 3, "
              "95 % below 7.81):")
        for m in modes:
            v = [r for r in rows if r["mode"] == m and r["valid"] and r["filter_sigma_deg"] > 0]
            if not v:
                continue
            lb = [(r["filter_error_deg"] / r["filter_sigma_deg"]) ** 2 for r in v]
            seen_lb = [x for x, r in zip(lb, v) if r["optical"]]
            hid_lb = [x for x, r in zip(lb, v) if not r["optical"]]
            def fmt(xs):
                if not xs:
                    return "-"
                return f"N {len(xs):3d} mean {statistics.mean(xs):8.2f} median {statistics.median(xs):7.2f} " \
                       f"above 7.81 {100.0 * sum(x > 7.81 for x in xs) / len(xs):5.1f} %"
            print(f"  {m:<26} seen: {fmt(seen_lb)} | hidden: {fmt(hid_lb)} | "
                  f"median error {statistics.median(r['filter_error_deg'] for r in v):.3f} deg, "
                  f"median sigma {statistics.median(r['filter_sigma_deg'] for r in v):.3f} deg")
    for pair in a.pair:
        ma, mb = pair.split(",")
        by = defaultdict(dict)
        for r in rows:
            if r["valid"] and r["mode"] in (ma, mb):
                by[(r["case"], r["reorientation"])][r["mode"]] = r
        cases = sorted({k[0] for k in by})
        both = {c: [v for k, v in by.items() if k[0] == c and ma in v and mb in v] for c in cases}
        rng = random.Random(1)

        def diff(sample_cases):
            pts = [p for c in sample_cases for p in both[c]]
            if not pts:
                return float("nan"), float("nan")
            return (mad([p[ma]["error_inclination_deg"] for p in pts]) - mad([p[mb]["error_inclination_deg"] for p in pts]),
                    mad([p[ma]["error_anteversion_deg"] for p in pts]) - mad([p[mb]["error_anteversion_deg"] for p in pts]))

        d0 = diff(cases)
        boots = [diff([rng.choice(cases) for _ in cases]) for _ in range(a.boot)]
        n = sum(len(v) for v in both.values())
        for axis, name in ((0, "inclination"), (1, "anteversion")):
            b = sorted(x[axis] for x in boots)
            lo, hi = b[int(0.025 * len(b))], b[int(0.975 * len(b)) - 1]
            print(f"MAD({ma}) - MAD({mb}), {name}, on the {n} both show: {d0[axis]:+.3f} deg, "
                  f"95 % case-bootstrap interval [{lo:+.3f}, {hi:+.3f}] ({len(cases)} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
