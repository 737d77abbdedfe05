#!/usr/bin/env python3
"""Writes the valid bases (valid/) and the hand-made malformed text inputs of this corpus.

Each malformed file is a valid base with one edit; tests/tests/malformed/ (one module per loader) names the edit and
the exact error it must give. Binary cases (parquet, feather, burnpack) are built by the tests
from the fixtures in tests/src/fixtures.rs. Run from this folder: python3 make_corpus.py
"""
import json, os, re

def w(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)

# ---------- AV2 log map: a straight two-lane road along +x ----------
def pt(x, y):
    return {"x": x, "y": y, "z": 0.0}

def seg(i, x0, x1, succ, pred):
    xs = [x0 + (x1 - x0) * k / 4 for k in range(5)]
    return {
        "centerline": [pt(x, 0.0) for x in xs],
        "id": i,
        "is_intersection": False,
        "lane_type": "VEHICLE",
        "left_lane_boundary": [pt(x, 1.75) for x in xs],
        "left_lane_mark_type": "SOLID_WHITE",
        "left_neighbor_id": None,
        "predecessors": pred,
        "right_lane_boundary": [pt(x, -1.75) for x in xs],
        "right_lane_mark_type": "SOLID_WHITE",
        "right_neighbor_id": None,
        "successors": succ,
    }

def av2_map():
    return {
        "drivable_areas": {"30": {"area_boundary": [pt(-5, -5), pt(205, -5), pt(205, 5), pt(-5, 5)], "id": 30}},
        "lane_segments": {"1": seg(1, 0.0, 100.0, [2], []), "2": seg(2, 100.0, 200.0, [], [1])},
        "pedestrian_crossings": {"40": {"edge1": [pt(150, -5), pt(150, 5)], "edge2": [pt(153, -5), pt(153, 5)], "id": 40}},
    }

def dump(m):
    return json.dumps(m, indent=1) + "\n"

w("valid/av2_map.json", dump(av2_map()))
base = dump(av2_map())
w("av2_map/truncated.json", base[: len(base) // 2])
m = av2_map(); m["lane_segments"]["1"]["id"] = "one"
w("av2_map/wrong_type_id.json", dump(m))
m = av2_map(); del m["lane_segments"]["2"]["successors"]
w("av2_map/missing_successors.json", dump(m))
m = av2_map(); m["lane_segments"]["1"]["left_lane_boundary"] = []; m["lane_segments"]["1"]["centerline"] = []
w("av2_map/empty_polyline.json", dump(m))
m = av2_map(); m["drivable_areas"]["30"]["area_boundary"] = [pt(-5, -5), pt(205, 5), pt(205, -5), pt(-5, 5)]
w("av2_map/self_intersecting_area.json", dump(m))
# A repeated key: JSON parsers keep the last one silently unless asked.
text = base.replace('"2": {', '"1": {', 1)
w("av2_map/duplicate_segment_key.json", text)
m = av2_map(); m["lane_segments"]["1"]["centerline"][2]["x"] = 1e400
w("av2_map/overflow_number.json", dump(m).replace("Infinity", "1e400"))

# ---------- CommonRoad XML: the same road, two lanelets, two cars ----------
def xml_point(x, y):
    return f"<point><x>{x}</x><y>{y}</y></point>"

def lanelet(i, x0, x1, succ=None, pred=None):
    xs = [x0 + (x1 - x0) * k / 4 for k in range(5)]
    out = [f'  <lanelet id="{i}">', "    <leftBound>" + "".join(xml_point(x, 1.75) for x in xs) + "</leftBound>",
           "    <rightBound>" + "".join(xml_point(x, -1.75) for x in xs) + "</rightBound>"]
    if pred:
        out.append(f'    <predecessor ref="{pred}"/>')
    if succ:
        out.append(f'    <successor ref="{succ}"/>')
    out.append("  </lanelet>")
    return "\n".join(out)

def state(tag, t, x, v):
    return (f"    <{tag}><position>{xml_point(x, 0.0)}</position><orientation><exact>0.0</exact></orientation>"
            f"<time><exact>{t}</exact></time><velocity><exact>{v}</exact></velocity></{tag}>")

def car(i, x0, v, steps=50):
    out = [f'  <dynamicObstacle id="{i}">', "    <type>car</type>",
           "    <shape><rectangle><length>4.5</length><width>1.9</width></rectangle></shape>",
           state("initialState", 0, x0, v), "    <trajectory>"]
    for t in range(1, steps):
        out.append("  " + state("state", t, round(x0 + v * 0.1 * t, 3), v))
    out += ["    </trajectory>", "  </dynamicObstacle>"]
    return "\n".join(out)

def commonroad(cars=None):
    cars = cars if cars is not None else [car(101, 20.0, 8.0), car(102, 45.0, 8.0)]
    return "\n".join(['<?xml version="1.0" ?>',
                      '<commonRoad benchmarkID="SOE_Test-1_1_T-1" commonRoadVersion="2020a" timeStepSize="0.1">',
                      lanelet(1, 0.0, 100.0, succ=2), lanelet(2, 100.0, 200.0, pred=1), *cars, "</commonRoad>", ""])

cr = commonroad()
w("valid/commonroad.xml", cr)
w("commonroad/truncated.xml", cr[: len(cr) // 2])
w("commonroad/wrong_type_length.xml", cr.replace("<length>4.5</length>", "<length>long</length>", 1))
w("commonroad/nan_position.xml", cr.replace("<x>21.6</x>", "<x>NaN</x>", 1))
w("commonroad/inf_velocity.xml", cr.replace("<velocity><exact>8.0</exact></velocity>", "<velocity><exact>inf</exact></velocity>", 1))
w("commonroad/dangling_successor.xml", cr.replace('<successor ref="2"/>', '<successor ref="99"/>', 1))
w("commonroad/duplicate_obstacle_id.xml", cr.replace('<dynamicObstacle id="102">', '<dynamicObstacle id="101">', 1))
# Time step 7 of car 101 becomes 5: repeats an earlier step.
w("commonroad/nonmonotonic_time.xml", re.sub(r"(<x>25\.6</x>.*?<time><exact>)7(</exact>)", r"\g<1>5\2", cr, count=1))
w("commonroad/empty_bound.xml", cr.replace("<leftBound>" + "".join(xml_point(x, 1.75) for x in [0.0, 25.0, 50.0, 75.0, 100.0]) + "</leftBound>", "<leftBound></leftBound>", 1))
# A time step of a billion: the importer would build a billion-step grid.
w("commonroad/huge_time_step.xml", cr.replace("<time><exact>49</exact>", "<time><exact>1000000000</exact>", 1))
w("commonroad/missing_orientation.xml", cr.replace("<orientation><exact>0.0</exact></orientation>", "", 1))

# ---------- Pipeline config (xtask --config): valid base and malformed variants ----------
cfg = """(
  seeds: 2,
  select_split: "train-val",
  select_mode: "nr",
  period: 2,
  curve_seeds: 0,
  test_splits: ["val", "test"],
  baselines: ["log", "idm", "pdm"],
  n_sweep: [2, 3],
  n_sweep_all_pairs: false,
  triples: false,
  same_run_ablation: false,
  selection_robustness: false,
  batch: 16,
  stats: (resamples: 500, permutations: 2000, level: 0.95, seed: 7),
)
"""
w("valid/config.ron", cfg)
w("config/unknown_key.ron", cfg.replace("  batch: 16,\n", "  batch: 16,\n  btach: 32,\n"))
w("config/wrong_type.ron", cfg.replace("seeds: 2,", 'seeds: "two",'))
w("config/truncated.ron", cfg[: cfg.index("  n_sweep:")])
w("config/other_version.ron", cfg.replace("(\n  seeds", "(\n  format_version: 2,\n  seeds", 1))
w("config/missing_field.ron", cfg.replace('  select_mode: "nr",\n', ""))
w("config/bad_split.ron", cfg.replace('select_split: "train-val"', 'select_split: "trian"'))
w("config/zero_batch.ron", cfg.replace("batch: 16", "batch: 0"))

# ---------- Scenario RON (soe's own format): valid/scenario.ron is soe-scenario's tiny_compact.ron ----------
sc = open("valid/scenario.ron").read()
def sw(name, old, new):
    assert old in sc, (name, old)
    w(f"scenario/{name}.ron", sc.replace(old, new, 1))
MAP_END = "    ],\n  ),\n  timestamps_us"
sw("self_intersecting_crosswalk", MAP_END,
   "    ],\n    crosswalks: [(id: 5, polygon: [(24.0, -2.0), (26.0, 2.0), (26.0, -2.0), (24.0, 2.0)])],\n  ),\n  timestamps_us")
sw("self_intersecting_drivable_area", MAP_END,
   "    ],\n    drivable_area: [[(0.0, -2.0), (50.0, 2.0), (50.0, -2.0), (0.0, 2.0)]],\n  ),\n  timestamps_us")
sw("empty_drivable_area", MAP_END, "    ],\n    drivable_area: [[(0.0, -2.0), (50.0, 2.0)]],\n  ),\n  timestamps_us")
sw("empty_centerline", "centerline: [(30.0, 0.0), (50.0, 0.0)]", "centerline: []")
sw("duplicate_roadblock_id", "      (\n        id: 12,\n        is_connector: false", "      (\n        id: 11,\n        is_connector: false")
sw("dangling_route_lane", "lanes: [1, 2, 3],\n  ),\n  mission_goal", "lanes: [1, 2, 4],\n  ),\n  mission_goal")
sw("dangling_neighbor", "        successors: [2],\n      ),", "        successors: [2],\n        left_neighbor: Some(42),\n      ),")
sw("inf_speed_limit", "speed_limit: Some(11.1)", "speed_limit: Some(inf)")
sw("nan_ego_heading", "pose: (x: 5.8, y: 0.0, heading: 0.0)", "pose: (x: 5.8, y: 0.0, heading: NaN)")
sw("repeated_timestamp", "timestamps_us: [1000000, 1100000, 1200000]", "timestamps_us: [1000000, 1100000, 1100000]")
sw("wrong_type_t0", "t0_index: 1,", 't0_index: "one",')
sw("unknown_field", "  t0_index: 1,\n", "  t0_index: 1,\n  t1_index: 2,\n")
sw("other_version", "format_version: 1,", "format_version: 2,")
sw("negative_agent_width", "width: 2.0,", "width: -2.0,")
w("scenario/truncated.ron", sc[: len(sc) * 2 // 3])
