#!/usr/bin/env python3
"""Regenerates the physics fixtures in tests/fixtures/ with the current build of `vtools`.

Run after a deliberate change of the physics defaults (and say so in the commit):

    cargo build --release && python3 tests/make-fixtures.py

- known_outcomes.json: for every original level (and FridgeMagnet), up to 3 recorded human
  placements that succeeded and 3 that failed in the original engine, taken from the rows
  marked Robust whose outcome this engine reproduces; for every validation level and the
  intro level, grid placements that solve it and that fail. tests/known_outcomes.rs replays them.
- digests.json: trajectory digests of a fixed list of placements, checked natively
  (tests/determinism.rs) and in wasm (tests/wasm_digests.rs), bit for bit.
"""
import csv
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VT = os.path.join(ROOT, "target", "release", "vtools")
OUT = os.path.join(ROOT, "tests", "fixtures")


def vt(*args):
    return subprocess.check_output([VT, *args], text=True)


def run(level, tool, x, y):
    return json.loads(vt("run", level, tool, repr(x), repr(y)))


def main():
    os.makedirs(OUT, exist_ok=True)
    rows = list(csv.DictReader(open(os.path.join(ROOT, "tests", "data", "humans_original.csv"))))
    known = []
    levels = sorted({r["Trial"] for r in rows})
    for level in levels:
        for want in (True, False):
            picked = []
            # Robust rows first (their original outcome does not hinge on a pixel); other
            # recorded rows only where no robust one is reproduced (Shafts_B's successes).
            for robust in ("True", "False"):
                for i, r in enumerate(rows):
                    if len(picked) == 3:
                        break
                    if r["Trial"] != level or r["Robust"] != robust or (r["SuccessPlace"] == "True") != want:
                        continue
                    x, y = float(r["PosX"]), float(r["PosY"])
                    o = run(level, r["Tool"], x, y)["outcome"]
                    if (o["status"] == "solved") != want:
                        continue
                    picked.append({"level": level, "tool": r["Tool"], "x": x, "y": y, "solved": want,
                                   "source": f"humans_original.csv line {i + 2}, Robust={robust}"})
                if picked:
                    break
            if not picked:
                sys.exit(f"no recorded {'success' if want else 'failure'} of {level} is reproduced")
            known.extend(picked)
    others = json.loads(vt("levels", "--json"))
    for e in others:
        if e["group"] not in ("validation", "intro"):
            continue
        level = e["id"]
        pts = "/tmp/vtools-fixture-grid.csv"
        found = {True: None, False: None}
        for step in ("25", "10"):
            if all(found.values()):
                break
            vt("grid", level, "--step", step, "--points", pts)
            for p in csv.DictReader(open(pts)):
                if p["valid"] != "true":
                    continue
                s = p["solved"] == "true"
                if found[s] is None:
                    found[s] = {"level": level, "tool": p["tool"], "x": float(p["x"]), "y": float(p["y"]),
                                "solved": s, "source": f"grid search, step {step}"}
        for s in (True, False):
            if found[s] is None:
                sys.exit(f"no {'solving' if s else 'failing'} placement found for {level}")
            known.append(found[s])
    json.dump(known, open(os.path.join(OUT, "known_outcomes.json"), "w"), indent=1)

    digests = []
    for (level, tool, x, y) in [("Basic", "obj1", 90.0, 300.0), ("Basic", "obj2", 82.0, 416.0),
                                ("Towers_A", "obj3", 317.0, 229.0), ("Catapult", "obj2", 409.0, 541.0),
                                ("Chaining", "obj1", 61.0, 568.0), ("Falling_A", "obj1", 300.0, 45.0),
                                ("Unsupport", "obj2", 561.0, 566.0), ("FridgeMagnet", "obj2", 27.0, 576.0),
                                ("Shove", "obj1", 100.0, 500.0), ("Launch_B", "obj2", 90.0, 574.0)]:
        r = run(level, tool, x, y)
        digests.append({"level": level, "tool": tool, "x": x, "y": y, "every": 11,
                        "status": r["outcome"]["status"], "steps": r["outcome"]["steps"], "digest": r["digest"]})
    json.dump(digests, open(os.path.join(OUT, "digests.json"), "w"), indent=1)
    print(f"{len(known)} known outcomes, {len(digests)} digests written to {OUT}")


if __name__ == "__main__":
    main()
