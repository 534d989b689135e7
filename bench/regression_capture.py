"""The request set of ``bench/regression.py``, run against the app of the tree on PYTHONPATH.

``python bench/regression_capture.py OUT.json DATABASE_URL``: a migrated database; writes the
records (name, status, the labelled documents) that ``bench/regression.py`` compares.
"""

import copy
import json
import re
import sys

import numpy as np
from fastapi.testclient import TestClient

from service.app import create_app
from service.settings import Settings

out_path, db_url = sys.argv[1], sys.argv[2]
app = create_app(Settings(database_url=db_url, auth="off"))
records = []
ids = {}


def label(text):
    for plan_id, name in ids.items():
        text = text.replace(plan_id, name)
    text = re.sub(r'"created_at":\s*"[^"]*"', '"created_at": "<time>"', text)
    text = re.sub(r'"request_id":\s*"[^"]*"', '"request_id": "<request>"', text)
    return text


PAPER_FRAME = {"proximal_ring_sides_mm": [100, 100, 100], "distal_ring_sides_mm": [100, 100, 100]}
OFF = {"q_x_mm": 5, "q_y_mm": 6, "r_x_mm": 7, "r_y_mm": 8, "delta_0_deg": 60}
PAPER = {
    1: {
        "e_x_mm": -25.9,
        "e_y_mm": -17.0,
        "e_z_mm": 2.1,
        "b_mm": 120,
        "c_L_mm": 75.8,
        "beta_L_deg": 12.48,
        "beta_AP_deg": 19.01,
        **OFF,
        "delta_Ax_deg": -3.87,
    },
    2: {
        "e_x_mm": -35.8,
        "e_y_mm": 10.3,
        "e_z_mm": 10.0,
        "b_mm": 120,
        "c_L_mm": 70.5,
        "beta_L_deg": -6.75,
        "beta_AP_deg": 28.34,
        **OFF,
        "delta_Ax_deg": 20,
        "h_0_mm": 200,
    },
    3: {
        "e_x_mm": -66.4,
        "e_y_mm": 31.1,
        "e_z_mm": 15.8,
        "b_L_mm": 116.1,
        "c_L_mm": 70.5,
        "beta_L_deg": -6.75,
        "beta_AP_deg": 28.34,
        "beta_L_prox_deg": -10.35,
        "beta_AP_prox_deg": 15.0,
        **OFF,
        "delta_Ax_deg": 20,
        "h_0_mm": 200,
    },
}


def r(rng, lo, hi):
    return round(float(rng.uniform(lo, hi)), 2)


def random_frame(rng, six_six):
    if not six_six:
        side = rng.uniform(80.0, 200.0)
        return {
            "proximal_ring_sides_mm": [
                round(float(side * rng.uniform(0.85, 1.15)), 1) for _ in range(3)
            ],
            "distal_ring_sides_mm": [
                round(float(side * rng.uniform(0.85, 1.15)), 1) for _ in range(3)
            ],
        }
    half_p, half_d = np.radians(rng.uniform(6.0, 20.0, 2))
    prox = np.radians([0.0, 0.0, 120.0, 120.0, 240.0, 240.0]) + half_p * np.array(
        [-1, 1, -1, 1, -1, 1]
    )
    dist = np.radians([300.0, 60.0, 60.0, 180.0, 180.0, 300.0]) + half_d * np.array(
        [1, -1, 1, -1, 1, -1]
    )
    joints = []
    for ang in (prox, dist):
        radius = rng.uniform(60.0, 110.0)
        joints.append(
            [
                [round(float(radius * np.cos(a)), 3), round(float(radius * np.sin(a)), 3), 0.0]
                for a in ang
            ]
        )
    return {"proximal_joints_mm": joints[0], "distal_joints_mm": joints[1]}


def random_measurements(rng, case, six_six):
    b, c_l = r(rng, 80, 200), r(rng, 60, 150)
    m = {
        "c_L_mm": c_l,
        "beta_L_deg": r(rng, -25, 25),
        "beta_AP_deg": r(rng, -25, 25),
        "q_x_mm": r(rng, -15, 15),
        "q_y_mm": r(rng, -15, 15),
        "r_x_mm": r(rng, -15, 15),
        "r_y_mm": r(rng, -15, 15),
        "delta_0_deg": (0.0 if six_six else 60.0) + r(rng, -20, 20),
        "delta_Ax_deg": r(rng, -30, 30),
        "e_x_mm": r(rng, -30, 30),
        "e_y_mm": r(rng, -30, 30),
        "e_z_mm": r(rng, -5, 20),
    }
    if case == 1:
        m["b_mm"] = b
    elif case == 2:
        m.update(b_mm=b, h_0_mm=round(b + c_l * float(rng.uniform(0.85, 1.1)), 2))
    else:
        m.update(
            b_L_mm=b,
            h_0_mm=round(b + c_l * float(rng.uniform(0.85, 1.1)), 2),
            beta_L_prox_deg=r(rng, -15, 15),
            beta_AP_prox_deg=r(rng, -15, 15),
        )
    return m


def random_correction(rng, k):
    c = {}
    if k % 3 != 0:
        c["steps"] = int(rng.integers(1, 40))
    c["adjustments_per_day"] = int(rng.integers(1, 5))
    if k % 2:
        c["trajectory"] = "straight_line"
    if k % 4 == 1:
        c["start_date"] = f"2027-0{1 + k % 9}-1{k % 10}"
    if k % 5 == 2:
        c["max_rate_mm_per_day"] = r(rng, 0.5, 3.0)
    if k % 7 == 3:
        c["structures_at_risk"] = [
            {
                "name": f"nerve {k}",
                "position_mm": [r(rng, -30, 30), r(rng, -30, 30), r(rng, -40, 40)],
            },
            {
                "name": "vessel",
                "position_mm": [r(rng, -20, 20), r(rng, -20, 20), r(rng, -20, 20)],
                "max_rate_mm_per_day": r(rng, 0.5, 2.0),
            },
        ]
    return c


def residual(body, rng):
    """A revision of a case-1 plan: the small deformity left after the correction."""
    rev = copy.deepcopy(body)
    m = rev["measurements"]
    for name in ("e_x_mm", "e_y_mm", "e_z_mm", "beta_L_deg", "beta_AP_deg", "delta_Ax_deg"):
        m[name] = r(rng, -1.5, 1.5)
    rev["correction"] = random_correction(rng, int(rng.integers(0, 100)))
    return rev


client_cm = TestClient(app, raise_server_exceptions=False)
client = client_cm.__enter__()


def plan(name, body, parent=None):
    path = "/v1/plans" if parent is None else f"/v1/plans/{parent}/revisions"
    resp = client.post(path, json=body)
    rec = {
        "name": name,
        "kind": "plan" if parent is None else "revision",
        "status": resp.status_code,
    }
    if resp.status_code == 201:
        plan_id = resp.json()["id"]
        ids[plan_id] = f"<plan {len(ids)}>"
        rec["document"] = label(resp.text)
        got = client.get(f"/v1/plans/{plan_id}")
        rec["stored_equal"] = got.text == resp.text
        sched = client.get(f"/v1/plans/{plan_id}/schedule", headers={"Accept": "application/json"})
        rec["schedule_json"] = label(sched.text)
        csv = client.get(f"/v1/plans/{plan_id}/schedule", headers={"Accept": "text/csv"})
        rec["schedule_csv"] = label(csv.text)
        records.append(rec)
        return plan_id, resp.json()
    rec["problem"] = label(resp.text)
    records.append(rec)
    return None, None


rng = np.random.default_rng(20261216)
patient = 0


def pref():
    global patient
    patient += 1
    return f"REG-{patient:04d}"


# The paper's examples under every calendar and trajectory option.
options = [
    {"steps": 10},
    {"steps": 1},
    {"steps": 57},
    {},
    {"adjustments_per_day": 2},
    {"adjustments_per_day": 3, "start_date": "2027-01-04"},
    {"adjustments_per_day": 4},
    {"trajectory": "straight_line"},
    {"trajectory": "straight_line", "steps": 12},
    {"steps": 10, "max_rate_mm_per_day": 5.0},
    {"steps": 10, "max_rate_mm_per_day": 0.5},
    {"max_rate_mm_per_day": 2.5, "start_date": "2030-12-30"},
    {
        "structures_at_risk": [
            {"name": "peroneal nerve", "position_mm": [20, -15, 10], "max_rate_mm_per_day": 0.5}
        ]
    },
    # Given steps or days over the pace, planned under the overrides (the refusal's breach
    # and the bound of what keeping the pace takes, in the warning).
    {"steps": 10, "overrides": ["rate_limit", "bone_contact"]},
    {"days": 4, "adjustments_per_day": 2, "overrides": ["rate_limit", "bone_contact"]},
]
for number in (1, 2, 3):
    for o in options:
        body = {
            "patient_ref": pref(),
            "frame": copy.deepcopy(PAPER_FRAME),
            "mounting_case": number,
            "measurements": dict(PAPER[number]),
            "correction": dict(o),
        }
        pid, doc = plan(f"paper {number} {json.dumps(o, sort_keys=True)}", body)
        if pid is not None and number == 1:
            plan(f"revision of paper 1 {json.dumps(o)}", residual(body, rng), parent=pid)

# Seeded random frames for all three cases, 3-3 and 6-6.
made = 0
k = 0
while made < 230 and k < 600:
    k += 1
    six_six = k % 6 == 5
    case = 1 + k % 3
    body = {
        "patient_ref": pref(),
        "frame": random_frame(rng, six_six),
        "mounting_case": case,
        "measurements": random_measurements(rng, case, six_six),
        "correction": random_correction(rng, k),
    }
    pid, doc = plan(f"random {k}", body)
    if pid is None:
        continue
    made += 1
    if case == 1 and k % 4 == 1:
        plan(f"revision of random {k}", residual(body, rng), parent=pid)

# Long lengthenings, so struts change size on the way.
for k, ez in enumerate((-40, -60, -80, 30)):
    m = dict(PAPER[1])
    m["e_z_mm"] = ez
    m["b_mm"] = 150 + 10 * k
    body = {
        "patient_ref": pref(),
        "frame": {
            "proximal_ring_sides_mm": [160, 160, 160],
            "distal_ring_sides_mm": [160, 160, 160],
        },
        "mounting_case": 1,
        "measurements": m,
        "correction": {"adjustments_per_day": 1 + k % 4, "start_date": "2027-02-01"},
    }
    plan(f"lengthening {ez}", body)

# Refusals the validation and the core make.
bad = [
    {
        "patient_ref": pref(),
        "frame": PAPER_FRAME,
        "mounting_case": 1,
        "measurements": {},
        "correction": {},
    },
    {
        "patient_ref": pref(),
        "frame": {"proximal_ring_sides_mm": [100, 10, 10], "distal_ring_sides_mm": [100, 100, 100]},
        "mounting_case": 1,
        "measurements": PAPER[1],
        "correction": {},
    },
    {
        "patient_ref": pref(),
        "frame": PAPER_FRAME,
        "mounting_case": 1,
        "measurements": dict(PAPER[1], beta_L_deg=89.5),
        "correction": {},
    },
    {
        "patient_ref": pref(),
        "frame": PAPER_FRAME,
        "mounting_case": 3,
        "measurements": dict(PAPER[3], beta_L_prox_deg=89.5),
        "correction": {},
    },
    {
        "patient_ref": pref(),
        "frame": PAPER_FRAME,
        "mounting_case": 1,
        "measurements": PAPER[1],
        "correction": {"steps": 5000},
    },
    {
        "patient_ref": pref(),
        "frame": PAPER_FRAME,
        "mounting_case": 1,
        "measurements": PAPER[1],
        "correction": {"steps": 2, "max_rate_mm_per_day": 0.5},
    },
    {
        "patient_ref": pref(),
        "frame": PAPER_FRAME,
        "mounting_case": 1,
        "measurements": PAPER[1],
        "correction": {"max_rate_mm_per_day": 0.001},
    },
    {
        "patient_ref": pref(),
        "frame": PAPER_FRAME,
        "mounting_case": 2,
        "measurements": dict(PAPER[2], h_0_mm=20),
        "correction": {},
    },
    {
        "patient_ref": pref(),
        "frame": PAPER_FRAME,
        "mounting_case": 1,
        "measurements": dict(PAPER[1], e_z_mm=-400),
        "correction": {},
    },
]
for i, body in enumerate(bad):
    plan(f"refused {i}", body)
first = next(iter(ids))
plan("revision for another patient", {**bad[2], "measurements": PAPER[1]}, parent=first)

# Forward and inverse kinematics.
for k in range(12):
    frame = PAPER_FRAME if k < 3 else random_frame(rng, False)
    lengths = [round(float(v), 2) for v in rng.uniform(95, 125, 6)]
    for all_modes in (False, True):
        resp = client.post(
            "/v1/forward-kinematics",
            json={"frame": frame, "strut_lengths_mm": lengths, "all_assembly_modes": all_modes},
        )
        records.append(
            {
                "name": f"forward {k} {all_modes}",
                "status": resp.status_code,
                "body": label(resp.text),
            }
        )
for number in (1, 2, 3):
    resp = client.post(
        "/v1/inverse-kinematics",
        json={"frame": PAPER_FRAME, "mounting_case": number, "measurements": PAPER[number]},
    )
    records.append(
        {"name": f"inverse {number}", "status": resp.status_code, "body": label(resp.text)}
    )

records.append(
    {
        "name": "openapi",
        "body": json.dumps(client.get("/openapi.json").json(), indent=1, sort_keys=True),
    }
)
client_cm.__exit__(None, None, None)
with open(out_path, "w") as f:
    json.dump(records, f)
