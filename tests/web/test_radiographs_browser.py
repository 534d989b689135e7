"""From two image files to a printed prescription, in a real headless Chromium: a clinician
opens the planning form, starts from the radiographs, adds an AP and a lateral image drawn from
a known limb, drags every landmark onto the point the drawing projects there (one point also
moved with the arrow keys), reads the values, and plans from them.

The images are synthetic radiographs of tests/core/test_landmarks.py's drawn limb (the two bone
fragments as cylinders, the ring edge-on), projected with each view's own magnification: the
deformity and the reference ring's offsets the stored plan holds are the drawing's, within 0.5
deg and 0.5 mm (offsets 1 mm), the plan's mounting pose puts the distal ring where the drawing
has it, and no measurement was typed (only the rings' size is chosen). The plan names the
landmark set "Plan from these" stored, and its revision's form reopens it on the images.
"""

from __future__ import annotations

import io
import re
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image, ImageDraw

from gsfixator_core.geometry.rotation import rot_matrix
from tests.core.test_landmarks import (
    A1_RADIUS_MM,
    RING_DIAMETER_MM,
    Camera,
    Limb,
    clinical_limb,
    drawn_clinical,
    gxyz,
    with_distal_ring,
)
from tests.service.conftest import KeyMaker
from tests.web.live import LiveServer, sign_in
from tests.web.test_pages_browser import plan_of

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

# Coarser detectors than the core tests' so that one screen pixel is about one image pixel.
AP = Camera(
    "ap",
    magnification=1.12,
    detector_mm_per_px=0.33,
    turn_deg=3.0,
    image_right="medial",
    centre_px=(400.0, 150.0),
)
LATERAL = Camera(
    "lateral",
    magnification=1.18,
    detector_mm_per_px=0.35,
    turn_deg=-2.0,
    image_right="anterior",
    centre_px=(400.0, 150.0),
)
SIZE_PX = (800, 1000)
#: The axial rotation typed from the clinical examination (external), deg: the one choice of
#: the deformity the radiographs cannot show.
ROTATION_DEG = 5.0
BONE_DIAMETER_MM = 30.0


def radiograph(limb: Limb, camera: Camera) -> bytes:
    """A PNG of the limb on ``camera``: the ring edge-on, each fragment a cylinder (its outline
    at the bone's radius either side of its projected axis), joint A1 a bright dot."""
    image = Image.new("L", SIZE_PX, 20)
    draw = ImageDraw.Draw(image)
    ring = camera.ring_diameter_px()
    draw.line([tuple(ring[0]), tuple(ring[1])], fill=200, width=6)
    scale = camera.magnification / camera.detector_mm_per_px
    for end, axis, sign in (
        (limb.proximal_end, limb.proximal_axis, -1.0),
        (limb.distal_end, limb.distal_axis, 1.0),
    ):
        unit = axis / np.linalg.norm(axis)
        a, b = camera.project(end), camera.project(end + sign * 140.0 * unit)
        along = (b - a) / np.linalg.norm(b - a)
        across = np.array([-along[1], along[0]]) * BONE_DIAMETER_MM / 2 * scale
        draw.polygon(
            [tuple(a + across), tuple(b + across), tuple(b - across), tuple(a - across)], fill=150
        )
    theta = np.radians(limb.a1_angle_deg)
    a1 = camera.project(A1_RADIUS_MM * np.array([np.cos(theta), np.sin(theta), 0.0]))
    draw.ellipse([tuple(a1 - 6), tuple(a1 + 6)], fill=255)
    assert limb.distal_ring_centre is not None and limb.b1 is not None
    g1, b1 = limb.distal_ring_centre, limb.b1
    for end in (g1 + (b1 - g1), g1 - (b1 - g1)):  # the distal ring through B1, edge-on-ish
        draw.line([tuple(camera.project(g1)), tuple(camera.project(end))], fill=200, width=6)
    b1_px = camera.project(b1)
    draw.ellipse([tuple(b1_px - 6), tuple(b1_px + 6)], fill=255)
    out = io.BytesIO()
    image.save(out, format="PNG")
    return out.getvalue()


def targets(limb: Limb, camera: Camera) -> dict[str, list[float]]:
    """Where each landmark point goes: the drawing's projected points, by ``data-point``."""
    view = limb.landmarks(camera, (1.0, 1.0))
    points: dict[str, list[float]] = {}
    for name in ("proximal_axis", "distal_axis", "ring_plane"):
        for i, p in enumerate(np.asarray(getattr(view, f"{name}_px"))):
            points[f"{name}.{i}"] = list(p)
    for name in ("proximal_end", "distal_end", "ring_centre", "a1", "distal_ring_centre", "b1"):
        points[f"{name}.0"] = list(np.asarray(getattr(view, f"{name}_px")))
    for i, p in enumerate(camera.ring_diameter_px()):
        points[f"calibration.{i}"] = list(p)
    return points


def drag(page: Any, view: str, point: str, target: list[float]) -> None:
    """Drag the point from where it is to the image pixel ``target``, with the mouse, as a
    surgeon does: looking where it landed, and dragging again if the view moved under the
    mouse meanwhile (an image loading refits its view) or another point lay on top of it."""
    circle = page.locator(f'section[data-view="{view}"] circle[data-point="{point}"]')
    for _ in range(4):
        box = circle.bounding_box()
        start = (box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        screen = circle.evaluate(
            """(c, t) => { const svg = c.ownerSVGElement; const p = svg.createSVGPoint();
            p.x = t[0]; p.y = t[1]; const q = p.matrixTransform(svg.getScreenCTM());
            return [q.x, q.y]; }""",
            target,
        )
        page.mouse.move(*start)
        page.mouse.down()
        page.mouse.move(screen[0], screen[1], steps=4)
        page.mouse.up()
        cx, cy = (float(circle.get_attribute(name) or "nan") for name in ("cx", "cy"))
        if abs(cx - target[0]) <= 1.5 and abs(cy - target[1]) <= 1.5:
            return
    raise AssertionError(f"{view} {point} not at {target} after dragging: at {cx}, {cy}")


def value(page: Any, name: str) -> tuple[float, str]:
    text = page.locator(f'#rg-results td[data-value="{name}"]').inner_text()
    match = re.match(r"([0-9.]+) (?:deg|mm) (\w+)", text)
    assert match, text
    return float(match[1]), match[2]


def test_two_images_to_a_prescription_without_typing_a_measurement(
    page: Any, live: LiveServer, module_keys: KeyMaker, database_url: str, tmp_path: Path
) -> None:
    page.set_viewport_size({"width": 1800, "height": 1100})
    # K 120 mm below the ring (as the examples' b), the distal ring 90 mm along the distal
    # fragment, 4 mm off its axis, B1 on A1's side: a frame whose struts stand as they can.
    limb = with_distal_ring(clinical_limb(20.0, distal_of_ring_mm=120.0), 90.0, 4.0, 20.0)
    files = {}
    for name, camera in (("ap", AP), ("lateral", LATERAL)):
        files[name] = tmp_path / f"{name}.png"
        files[name].write_bytes(radiograph(limb, camera))
    patient = f"MRN-R{uuid.uuid4().hex[:8]}"
    sign_in(page, live.url, module_keys("clinician"))
    page.goto(f"{live.url}/app/plans/new")
    page.get_by_role("link", name="Start from the radiographs").click()
    page.wait_for_url(re.compile(r"/app/radiographs/new$"))
    page.get_by_label("Patient reference").fill(patient)
    page.get_by_label("Side").select_option("right")
    page.get_by_label("Bone").select_option("tibia")
    page.get_by_label("Axial rotation from the clinical examination").fill(str(ROTATION_DEG))
    page.get_by_label("Axial rotation direction").select_option("external")
    for name, camera in (("ap", AP), ("lateral", LATERAL)):
        section = page.locator(f'section[data-view="{name}"]')
        section.get_by_label("The image's right edge is").select_option(camera.image_right)
        section.get_by_label("Diameter").fill(str(RING_DIAMETER_MM))
        section.get_by_label("Image file (DICOM, PNG or JPEG)").set_input_files(str(files[name]))
        section.locator("circle[data-point]").first.wait_for()
    for name, camera in (("ap", AP), ("lateral", LATERAL)):
        page.locator(f'section[data-view="{name}"] svg').scroll_into_view_if_needed()
        for point, target in targets(limb, camera).items():
            drag(page, name, point, target)

    # The keyboard moves the focused point: three pixels right, then back.
    a1 = page.locator('section[data-view="ap"] circle[data-point="a1.0"]')
    before = a1.get_attribute("aria-valuetext")
    a1.focus()
    for key in ("ArrowRight", "ArrowRight", "ArrowRight"):
        page.keyboard.press(key)
    moved = page.locator('section[data-view="ap"] circle[data-point="a1.0"]')
    assert moved.get_attribute("aria-valuetext") != before
    for key in ("ArrowLeft", "ArrowLeft", "ArrowLeft"):
        page.keyboard.press(key)
    assert (
        page.locator('section[data-view="ap"] circle[data-point="a1.0"]').get_attribute(
            "aria-valuetext"
        )
        == before
    )

    # the newest landmarks measured (the page marks its values busy until they are)
    page.wait_for_function(
        "() => { const t = document.querySelector('#rg-results td[data-value=length]');"
        " const r = document.getElementById('rg-results');"
        " return t && !r.hasAttribute('aria-busy')"
        " && !document.getElementById('rg-plan-button').disabled; }"
    )
    # The values shown are the drawing's, read back from its geometry.
    drawn = drawn_clinical(limb)
    for name, signed, words in (
        ("coronal", drawn["varus_deg"], ("varus", "valgus")),
        ("sagittal", drawn["procurvatum_deg"], ("procurvatum", "recurvatum")),
        ("coronal-translation", drawn["medial_translation_mm"], ("medial", "lateral")),
        ("sagittal-translation", drawn["anterior_translation_mm"], ("anterior", "posterior")),
        ("length", drawn["short_mm"], ("short", "long")),
    ):
        got, said = value(page, name)
        assert said == words[0 if signed >= 0 else 1], name
        assert got == pytest.approx(abs(signed), abs=0.5), name

    page.get_by_role("button", name="Plan from these").click()
    page.wait_for_selector('input[name="/frame/proximal_ring_sides_mm/0"]')
    # Only the frame as built (its rings) is chosen; every measurement came from the images.
    assert page.locator('input[name="/mounting_case"][value="1"]').is_checked()
    page.check('input[name="frame_kind"][value="triangles"]')
    for side in ("proximal", "distal"):
        for i in range(3):
            page.locator(f'[name="/frame/{side}_ring_sides_mm/{i}"]').fill("170")
    page.get_by_role("button", name="Create plan").click()
    page.wait_for_load_state()
    summary = page.locator("#error-summary")
    assert summary.count() == 0, summary.inner_text()
    page.wait_for_url(re.compile(r"/app/plans/[0-9a-f-]{36}$"))
    plan = plan_of(database_url, page.url.rsplit("/", 1)[1])

    d = plan.request.deformity
    assert d is not None and plan.request.patient_ref == patient
    signed = d.signed()
    for name, drawn_value in drawn.items():
        assert signed[name] == pytest.approx(drawn_value, abs=0.5), name
    assert signed["internal_rotation_deg"] == -ROTATION_DEG  # typed: 5 external
    assert d.a1_angle == pytest.approx(limb.a1_angle_deg, abs=0.5)
    # The reference ring's offsets: GK = K of the drawing, in Gxyz.
    k = gxyz(limb.proximal_end, "right", limb.a1_angle_deg)
    m = plan.request.measurements
    assert (m.q_x_mm, m.q_y_mm, m.b_mm) == pytest.approx(tuple(k), abs=1.0)

    # The mounting pose puts the distal ring where the drawing has it, B1 included.
    step0 = plan.steps[0]
    assert limb.distal_ring_centre is not None and limb.b1 is not None
    centre = gxyz(limb.distal_ring_centre, "right", limb.a1_angle_deg)
    assert step0.distal_ring_center_mm == pytest.approx(list(centre), abs=1.0)
    towards_b1 = gxyz(limb.b1 - limb.distal_ring_centre, "right", limb.a1_angle_deg)
    e_u = rot_matrix(*np.radians(step0.rotation_deg))[:, 0]
    assert np.degrees(np.arccos(e_u @ towards_b1 / np.linalg.norm(towards_b1))) < 1.0

    # And the prescription prints.
    page.goto(f"{live.url}/app/plans/{plan.id}/prescription.html")
    assert "Strut" in page.content() or "strut" in page.content()

    # The plan names the landmarks it was measured on; its revision reopens them, every point
    # where it was dragged.
    assert plan.request.radiograph_landmarks_id is not None
    page.goto(f"{live.url}/app/plans/{plan.id}/revise")
    page.get_by_role("link", name="reopen the landmarks on the radiographs").click()
    page.wait_for_url(re.compile(r"/app/radiographs/new\?landmarks="))
    page.wait_for_function(
        "() => { const t = document.querySelector('#rg-results td[data-value=length]');"
        " return t && !document.getElementById('rg-results').hasAttribute('aria-busy'); }"
    )
    for name, camera in (("ap", AP), ("lateral", LATERAL)):
        for point, target in targets(limb, camera).items():
            circle = page.locator(f'section[data-view="{name}"] circle[data-point="{point}"]')
            at = [float(circle.get_attribute("cx")), float(circle.get_attribute("cy"))]
            assert at == pytest.approx(target, abs=1.5), (name, point)
    got, said = value(page, "coronal")
    assert said == "varus" and got == pytest.approx(drawn["varus_deg"], abs=0.5)
