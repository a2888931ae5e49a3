"""Two campaign folders of the same trials side by side (e.g. the paper's law in
bench/baseline/<campaign> and the whole-arm law run with --reuse): contact rates among all
trials, among the avoidable ones (the oracle's best minimum clearance >= 2 cm) and among those
avoidable in time (the oracle's latest start at least REACTION_S after the first object sets
off: a causal controller must see it move first), contacts while the arm moves, minimum
clearance, flange error, the fastest joint (a share of its speed limit, where recorded),
protective stops, why the avoidable trials had contact (unseen,
hidden from the camera, misjudged, seen late or in time) and, where recorded, the perception's
conservatism, over all links and over the links the camera could see.
Prints a markdown table and writes compare_<name>.json.

    python bench/compare_campaigns.py DIR_A DIR_B [--names A B] [--out bench/results]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from drake_srs.evaluate import earlier_records, perception_figures, run_figures

SEEN_SHARE = 0.5
"""A contact's object counts as unseen (or misjudged) when more than this share of the frames
in which some link was within 0.5 m of it reached the robot module with nothing (or with a
clearance over 2 cm above the truth); misjudged frames count as hidden unless as many are over
2 cm on the links the camera could see."""
REACTION_S = 0.15
"""s: the least time a causal controller needs from an object's first motion to its own: two
camera frames to see it move (2 × 20 ms), the camera's latency (≤ 50 ms) and the time ψ needs
to gather speed."""


def _start_s(record: dict) -> float:
    """When the first object sets off (s)."""
    return min(o["arrive_s"] - o["travel_m"] / o["speed_m_s"] for o in record["parameters"]["objects"])


def _cause(perception: dict | None, record: dict) -> str:
    """Why an avoidable trial had contact, as far as the records tell: what the robot module
    was given (SEEN_SHARE; a campaign without perception records, such as the paper's law's,
    counts every object as seen), then how much time the oracle left after the object set off."""
    counted = max(perception["frames_counted"], 1) if perception else 1
    if perception and perception["frames_missed"] > SEEN_SHARE * counted:
        return "unseen"
    if perception and perception["frames_over_2cm"] > SEEN_SHARE * counted:  # hidden, unless over on what it saw
        seen_over = perception.get("frames_over_2cm_observable", perception["frames_over_2cm"])
        return "misjudged" if seen_over > SEEN_SHARE * counted else "hidden"
    late = record["oracle"]["latest_start_s"] is None or record["oracle"]["latest_start_s"] < _start_s(record) + 0.3
    return "seen, late (latest start < set-off + 0.3 s)" if late else "seen, in time"


def _rate(hits: int, among: int) -> str:
    return f"{100.0 * hits / among:.1f} % ({hits}/{among})" if among else "-"


def figures(records: dict[int, dict], indices: list[int]) -> dict:
    """What the avoidance runs of `indices` add up to."""
    runs = [records[i]["avoidance"] for i in indices]
    oracle = [records[i]["oracle"] for i in indices]
    avoidable = [o["avoidable"] for o in oracle]
    in_time = [o["avoidable"] and o["latest_start_s"] is not None
               and o["latest_start_s"] >= _start_s(records[i]) + REACTION_S for i, o in zip(indices, oracle)]
    contact = [bool(r["collision"]) for r in runs]
    pooled = run_figures(runs, np.array(avoidable, dtype=bool))
    out = {
        "trials": len(indices),
        "contact_all": pooled["contacts"],
        "avoidable": int(sum(avoidable)), "contact_avoidable": int(sum(c and a for c, a in zip(contact, avoidable))),
        "avoidable_in_time": int(sum(in_time)), "contact_avoidable_in_time": int(sum(c and a for c, a in zip(contact, in_time))),
        "contact_moving": pooled["contacts_while_moving"],
        "min_clearance_median_m": pooled["min_clearance_median_m"], "min_clearance_p5_m": pooled["min_clearance_p5_m"],
        "flange_error_max_m": pooled["ee_position_error_max_m"],
        "flange_error_max_rad": pooled["ee_orientation_error_max_rad"],
        "protective_stop_trials": sum(1 for r in runs if (r.get("protective_stop_s") or 0) > 0),
        "joint_speed_ratio_max": pooled["joint_speed_ratio_max"],
    }
    causes = {"unseen": 0, "hidden": 0, "misjudged": 0, "seen, late (latest start < set-off + 0.3 s)": 0, "seen, in time": 0}
    for i, r, c, a in zip(indices, runs, contact, avoidable):
        if c and a:
            causes[_cause(r.get("perception"), records[i])] += 1
    out["contact_avoidable_by_cause"] = causes
    seen = [r["perception"] for r in runs if r.get("perception")]
    if seen:
        out["perception"] = perception_figures(runs)
        with_point = out["perception"]["frames_counted"] - sum(p["frames_missed"] for p in seen)
        over = sum(p["frames_over_2cm"] for p in seen)
        out["perception"]["within_2cm_share_of_seen"] = 1.0 - over / max(with_point, 1)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs=2, type=Path)
    parser.add_argument("--names", nargs=2, default=None)
    parser.add_argument("--out", type=Path, default=Path("bench/results"))
    args = parser.parse_args(argv)
    names = args.names or [folder.name for folder in args.folders]
    records = [earlier_records(folder) for folder in args.folders]
    indices = sorted(set(records[0]) & set(records[1]))
    same = [i for i in indices if records[0][i]["parameters"] == records[1][i]["parameters"]]
    table = {name: figures(r, same) for name, r in zip(names, records)}
    rows = [("trials", "trials"), ("contact, all", ("contact_all", "trials")),
            ("contact, avoidable", ("contact_avoidable", "avoidable")),
            (f"contact, avoidable in time (latest start ≥ set-off + {REACTION_S} s)",
             ("contact_avoidable_in_time", "avoidable_in_time")),
            ("contact while the arm moves, of all", ("contact_moving", "trials"))]
    print(f"| {len(same)} trials | " + " | ".join(names) + " |")
    print("| --- | " + " | ".join("---" for _ in names) + " |")
    for label, key in rows[1:]:
        print(f"| {label} | " + " | ".join(_rate(table[n][key[0]], table[n][key[1]]) for n in names) + " |")
    for label, key, scale, unit in (("min clearance, median", "min_clearance_median_m", 1e3, "mm"),
                                    ("min clearance, p5", "min_clearance_p5_m", 1e3, "mm"),
                                    ("worst flange error", "flange_error_max_m", 1e3, "mm")):
        print(f"| {label} | " + " | ".join(f"{table[n][key] * scale:+.1f} {unit}" for n in names) + " |")
    fastest = [table[n]["joint_speed_ratio_max"] for n in names]
    print("| fastest joint, share of its speed limit | "
          + " | ".join("-" if f is None else f"{f:.2f}" for f in fastest) + " |")
    print("| trials with a protective stop | " + " | ".join(str(table[n]["protective_stop_trials"]) for n in names) + " |")
    for cause in table[names[0]]["contact_avoidable_by_cause"]:
        print(f"| contact, avoidable: {cause} | " + " | ".join(
            str(table[n]["contact_avoidable_by_cause"][cause]) for n in names) + " |")
    for label, key in (("perception: counted frames within 2 cm", "frames_within_2cm_share"),
                       ("perception: frames within 2 cm on the links the camera could see",
                        "observable_within_2cm_share"),
                       ("perception: counted frames with a link hidden from the camera", "frames_hidden_share"),
                       ("perception: frames without a ball on the arm", "frames_without_arm_point_share")):
        shares = [table[n].get("perception", {}).get(key) for n in names]
        print(f"| {label} | " + " | ".join("-" if share is None else f"{100 * share:.2f} %" for share in shares) + " |")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"compare_{'_'.join(names)}.json"
    path.write_text(json.dumps({"folders": [str(f) for f in args.folders], "figures": table}, indent=1) + "\n")
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
