// Planning on the radiographs: both images side by side, landmarks dragged with the mouse, touch
// or the arrow keys, the values computed by the service (POST /app/radiographs/measure runs the
// same code as the API) as the points move, then "Plan from these" opens the planning form.
// Plain SVG and pointer events; nothing is loaded from elsewhere.
"use strict";
(function () {
  var root = document.getElementById("radiographs");
  if (!root) return;
  var prefix = root.dataset.prefix;
  var csrfField = root.dataset.csrfField;
  var csrfToken = root.dataset.csrfToken;
  var SVG = "http://www.w3.org/2000/svg";

  // Each landmark: its name in the request, how many points, its label, where it starts
  // (fractions of the image's width and height), its colour.
  var LANDMARKS = [
    ["ring_plane", 2, "ring plane", [[0.25, 0.2], [0.75, 0.2]], "#1f77b4"],
    ["ring_centre", 1, "ring centre", [[0.5, 0.2]], "#1f77b4"],
    ["a1", 1, "joint A1", [[0.68, 0.2]], "#9467bd"],
    ["proximal_axis", 2, "proximal axis", [[0.5, 0.28], [0.5, 0.42]], "#2ca02c"],
    ["proximal_end", 1, "proximal fragment end", [[0.5, 0.5]], "#2ca02c"],
    ["distal_end", 1, "distal fragment end", [[0.52, 0.56]], "#d62728"],
    ["distal_axis", 2, "distal axis", [[0.52, 0.64], [0.52, 0.8]], "#d62728"],
    ["distal_ring_centre", 1, "distal ring centre", [[0.5, 0.9]], "#17becf"],
    ["b1", 1, "distal joint B1", [[0.68, 0.9]], "#8c564b"],
    ["calibration", 2, "calibration", [[0.15, 0.1], [0.85, 0.1]], "#ff7f0e"]
  ];

  var views = {};
  Array.prototype.forEach.call(document.querySelectorAll(".radiograph-view"), function (el) {
    var view = {
      name: el.dataset.view,
      el: el,
      svg: el.querySelector("[data-role=svg]"),
      state: el.querySelector("[data-role=state]"),
      scale: el.querySelector("[data-role=scale]"),
      radiograph: null,
      points: {},
      box: null
    };
    views[view.name] = view;
    el.querySelector("[data-role=file]").addEventListener("change", function (event) {
      var file = event.target.files[0];
      if (file) upload(view, file);
    });
    ["right", "calibration", "diameter", "magnification"].forEach(function (role) {
      el.querySelector("[data-role=" + role + "]").addEventListener("change", schedule);
    });
    el.querySelector("[data-role=zoom-in]").addEventListener("click", function () { zoom(view, 0.8); });
    el.querySelector("[data-role=zoom-out]").addEventListener("click", function () { zoom(view, 1.25); });
    el.querySelector("[data-role=zoom-reset]").addEventListener("click", function () { fit(view); });
  });
  ["rg-side", "rg-bone", "rg-rotation", "rg-rotation-type", "rg-patient"].forEach(function (id) {
    document.getElementById(id).addEventListener("change", schedule);
  });

  function form(fields) {
    var body = new URLSearchParams();
    body.set(csrfField, csrfToken);
    Object.keys(fields).forEach(function (k) { body.set(k, fields[k]); });
    return body;
  }

  function upload(view, file) {
    var patient = document.getElementById("rg-patient").value.trim();
    if (!patient) {
      view.state.textContent = "Give the patient reference first, then choose the file again.";
      return;
    }
    view.state.textContent = "Reading " + file.name + "...";
    var reader = new FileReader();
    reader.onload = function () {
      var base64 = String(reader.result).split(",")[1] || "";
      view.state.textContent = "Storing " + file.name + "...";
      fetch(prefix + "/radiographs/upload", {
        method: "POST",
        credentials: "same-origin",
        body: form({view: view.name, patient_ref: patient, image_base64: base64})
      }).then(function (r) {
        return r.json().then(function (body) { return {ok: r.ok, body: body}; });
      }).then(function (answer) {
        if (!answer.ok) {
          view.state.textContent = answer.body.detail || "The image was refused.";
          return;
        }
        show(view, answer.body);
      }).catch(function () {
        view.state.textContent = "The image could not be sent; try again.";
      });
    };
    reader.readAsDataURL(file);
  }

  function show(view, radiograph) {
    view.radiograph = radiograph;
    var w = radiograph.width_px, h = radiograph.height_px;
    view.points = {};
    LANDMARKS.forEach(function (l) {
      view.points[l[0]] = l[3].map(function (f) { return [f[0] * w, f[1] * h]; });
    });
    var select = view.el.querySelector("[data-role=calibration]");
    if (radiograph.pixel_spacing_mm) select.value = "pixel_spacing";
    view.state.textContent = w + " x " + h + " pixels" +
      (radiograph.pixel_spacing_mm ? ", pixel spacing " + radiograph.pixel_spacing_mm.join(" x ") + " mm" : "") +
      (radiograph.removed_elements.length ? "; identifying elements removed: " + radiograph.removed_elements.length : "");
    fit(view);
    schedule();
  }

  function fit(view) {
    if (!view.radiograph) return;
    view.box = [0, 0, view.radiograph.width_px, view.radiograph.height_px];
    view.svg.style.aspectRatio = view.radiograph.width_px + " / " + view.radiograph.height_px;
    draw(view);
  }

  function zoom(view, factor, cx, cy) {
    if (!view.box) return;
    var b = view.box;
    if (cx === undefined) { cx = b[0] + b[2] / 2; cy = b[1] + b[3] / 2; }
    var w = b[2] * factor, h = b[3] * factor;
    view.box = [cx - (cx - b[0]) * factor, cy - (cy - b[1]) * factor, w, h];
    draw(view);
  }

  function svgPoint(view, event) {
    var p = view.svg.createSVGPoint();
    p.x = event.clientX; p.y = event.clientY;
    var q = p.matrixTransform(view.svg.getScreenCTM().inverse());
    return [q.x, q.y];
  }

  function el(name, attrs) {
    var node = document.createElementNS(SVG, name);
    Object.keys(attrs).forEach(function (k) { node.setAttribute(k, attrs[k]); });
    return node;
  }

  function calibrationUsesPoints(view) {
    return view.el.querySelector("[data-role=calibration]").value !== "pixel_spacing";
  }

  function draw(view) {
    var svg = view.svg, b = view.box, r = view.radiograph;
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    if (!r) return;
    svg.setAttribute("viewBox", b.join(" "));
    var image = el("image", {x: 0, y: 0, width: r.width_px, height: r.height_px, "data-role": "image"});
    image.setAttribute("href", r.image_url);
    svg.appendChild(image);
    var radius = Math.max(b[2], b[3]) / 90;
    LANDMARKS.forEach(function (l) {
      if (l[0] === "calibration" && !calibrationUsesPoints(view)) return;
      var pts = view.points[l[0]];
      if (pts.length === 2) {
        svg.appendChild(el("line", {x1: pts[0][0], y1: pts[0][1], x2: pts[1][0], y2: pts[1][1],
          stroke: l[4], "stroke-width": radius / 3, "pointer-events": "none"}));
      }
    });
    LANDMARKS.forEach(function (l) {
      if (l[0] === "calibration" && !calibrationUsesPoints(view)) return;
      view.points[l[0]].forEach(function (p, i) {
        var label = view.name.toUpperCase() + " view: " + l[2] + (l[1] > 1 ? " point " + (i + 1) : "");
        var c = el("circle", {cx: p[0], cy: p[1], r: radius, fill: l[4], "fill-opacity": 0.55,
          stroke: "#fff", "stroke-width": radius / 4, tabindex: 0, role: "slider",
          "aria-label": label, "aria-valuetext": Math.round(p[0]) + ", " + Math.round(p[1]) + " pixels",
          "data-point": l[0] + "." + i, class: "landmark"});
        var title = el("title", {}); title.textContent = label; c.appendChild(title);
        bind(view, c, l[0], i);
        svg.appendChild(c);
      });
    });
    bindPan(view, image);
  }

  function move(view, name, index, p) {
    view.points[name][index] = p;
    var focused = document.activeElement && document.activeElement.getAttribute("data-point");
    draw(view);
    if (focused) {
      var again = view.svg.querySelector('[data-point="' + focused + '"]');
      if (again) again.focus();
    }
    schedule();
  }

  function bind(view, circle, name, index) {
    circle.addEventListener("pointerdown", function (event) {
      event.preventDefault();
      event.stopPropagation();
      circle.setPointerCapture(event.pointerId);
      var moved = function (e) {
        var p = svgPoint(view, e);
        view.points[name][index] = p;
        circle.setAttribute("cx", p[0]); circle.setAttribute("cy", p[1]);
      };
      var done = function (e) {
        moved(e);
        circle.removeEventListener("pointermove", moved);
        circle.removeEventListener("pointerup", done);
        circle.removeEventListener("pointercancel", done);
        move(view, name, index, view.points[name][index]);
      };
      circle.addEventListener("pointermove", moved);
      circle.addEventListener("pointerup", done);
      circle.addEventListener("pointercancel", done);
    });
    circle.addEventListener("keydown", function (event) {
      var step = event.shiftKey ? 10 : 1;
      var d = {ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step]}[event.key];
      if (!d) return;
      event.preventDefault();
      var p = view.points[name][index];
      move(view, name, index, [p[0] + d[0], p[1] + d[1]]);
    });
  }

  function bindPan(view, image) {
    image.addEventListener("pointerdown", function (event) {
      event.preventDefault();
      image.setPointerCapture(event.pointerId);
      var start = svgPoint(view, event), box = view.box.slice();
      var moved = function (e) {
        var ctm = view.svg.getScreenCTM();
        var dx = (e.clientX - event.clientX) / ctm.a, dy = (e.clientY - event.clientY) / ctm.d;
        view.box = [box[0] - dx, box[1] - dy, box[2], box[3]];
        view.svg.setAttribute("viewBox", view.box.join(" "));
      };
      var done = function () {
        image.removeEventListener("pointermove", moved);
        image.removeEventListener("pointerup", done);
        draw(view);
      };
      image.addEventListener("pointermove", moved);
      image.addEventListener("pointerup", done);
      return start;
    });
    view.svg.onwheel = function (event) {
      event.preventDefault();
      var p = svgPoint(view, event);
      zoom(view, event.deltaY < 0 ? 0.85 : 1 / 0.85, p[0], p[1]);
    };
  }

  function number(text) { var v = parseFloat(text); return isFinite(v) ? v : null; }

  function viewLandmarks(view) {
    var pts = view.points, el = view.el;
    var method = el.querySelector("[data-role=calibration]").value;
    var calibration = {method: method};
    if (method === "pixel_spacing") {
      calibration.magnification = number(el.querySelector("[data-role=magnification]").value);
    } else {
      calibration.points_px = pts.calibration;
      calibration.diameter_mm = number(el.querySelector("[data-role=diameter]").value);
    }
    return {
      radiograph_id: view.radiograph.id,
      image_right: el.querySelector("[data-role=right]").value,
      calibration: calibration,
      proximal_axis_px: pts.proximal_axis, distal_axis_px: pts.distal_axis,
      proximal_end_px: pts.proximal_end[0], distal_end_px: pts.distal_end[0],
      ring_centre_px: pts.ring_centre[0], ring_plane_px: pts.ring_plane, a1_px: pts.a1[0],
      distal_ring_centre_px: pts.distal_ring_centre[0], b1_px: pts.b1[0]
    };
  }

  var timer = null, sequence = 0, latest = null;
  function schedule() {
    // the values shown are marked stale until the newest landmarks are measured
    document.getElementById("rg-results").setAttribute("aria-busy", "true");
    if (timer) clearTimeout(timer);
    timer = setTimeout(measure, 120);
  }

  function measure() {
    var results = document.getElementById("rg-results");
    var error = document.getElementById("rg-error");
    var button = document.getElementById("rg-plan-button");
    if (!views.ap.radiograph || !views.lateral.radiograph) return;
    var deg = number(document.getElementById("rg-rotation").value) || 0;
    var type = document.getElementById("rg-rotation-type").value;
    var landmarks = {
      side: document.getElementById("rg-side").value,
      bone: document.getElementById("rg-bone").value,
      axial_rotation: {deg: Math.abs(deg), type: deg < 0 ? (type === "internal" ? "external" : "internal") : type},
      ap: viewLandmarks(views.ap),
      lateral: viewLandmarks(views.lateral)
    };
    var mine = ++sequence;
    fetch(prefix + "/radiographs/measure", {
      method: "POST", credentials: "same-origin", body: form({landmarks: JSON.stringify(landmarks)})
    }).then(function (r) {
      return r.json().then(function (body) { return {ok: r.ok, body: body}; });
    }).then(function (answer) {
      if (mine !== sequence) return;
      results.removeAttribute("aria-busy");
      if (!answer.ok) {
        var where = answer.body.errors && answer.body.errors[0] && answer.body.errors[0].pointer;
        error.textContent = (where ? where + ": " : "") + (answer.body.detail || "The landmarks were refused.");
        error.hidden = false;
        button.disabled = true;
        return;
      }
      error.hidden = true;
      latest = answer.body;
      results.replaceChildren(table(answer.body));
      ["ap", "lateral"].forEach(function (name) {
        var s = answer.body.mm_per_px[name];
        views[name].scale.textContent = "Scale at the bone: " + s[0].toFixed(4) + " mm per pixel";
      });
      // "Plan from these" stores these landmarks; the service fills the form from them
      document.getElementById("rg-landmarks").value = JSON.stringify(landmarks);
      button.disabled = false;
    });
  }

  function table(out) {
    var d = out.deformity, o = out.frame_offsets;
    var rows = [
      ["Coronal angulation", d.coronal_angulation.deg.toFixed(1) + " deg " + d.coronal_angulation.type, "coronal"],
      ["Sagittal angulation", d.sagittal_angulation.deg.toFixed(1) + " deg " + d.sagittal_angulation.type, "sagittal"],
      ["Axial rotation", d.axial_rotation.deg.toFixed(1) + " deg " + d.axial_rotation.type + " (clinical)", "rotation"],
      ["Coronal translation", d.coronal_translation.mm.toFixed(1) + " mm " + d.coronal_translation.type, "coronal-translation"],
      ["Sagittal translation", d.sagittal_translation.mm.toFixed(1) + " mm " + d.sagittal_translation.type, "sagittal-translation"],
      ["Length", d.axial_translation.mm.toFixed(1) + " mm " + d.axial_translation.type, "length"],
      ["Joint A1", d.a1_angle_deg.toFixed(1) + " deg from anterior towards lateral", "a1"],
      ["AP frame offset", o.ap.mm.toFixed(1) + " mm " + o.ap.type, "offset-ap"],
      ["Lateral frame offset", o.lateral.mm.toFixed(1) + " mm " + o.lateral.type, "offset-lateral"],
      ["Axial frame offset", o.axial.mm.toFixed(1) + " mm " + o.axial.type, "offset-axial"],
      ["Rotary frame offset", o.rotary.deg.toFixed(1) + " deg " + o.rotary.type + " of " + out.a1_direction, "offset-rotary"],
      ["Views agree within", out.view_disagreement_mm.toFixed(1) + " mm", "agreement"],
      ["Distal fragment on the lateral view (c_L)", out.paper_measurements.c_L_mm.toFixed(1) + " mm", "c-l"],
      ["Distal ring offset (r_x, r_y)", out.paper_measurements.r_x_mm.toFixed(1) + ", " + out.paper_measurements.r_y_mm.toFixed(1) + " mm", "r"],
      ["Distal ring rotation (delta_0)", out.paper_measurements.delta_0_deg.toFixed(1) + " deg", "delta-0"]
    ];
    var t = document.createElement("table");
    t.className = "radiograph-values";
    rows.forEach(function (row) {
      var tr = document.createElement("tr");
      var th = document.createElement("th"); th.scope = "row"; th.textContent = row[0];
      var td = document.createElement("td"); td.textContent = row[1]; td.setAttribute("data-value", row[2]);
      tr.appendChild(th); tr.appendChild(td); t.appendChild(tr);
    });
    return t;
  }

  // A stored landmark set reopened: its images, every point where it was placed.
  function reopen(stored) {
    var l = stored.landmarks;
    document.getElementById("rg-patient").value = stored.patient_ref;
    document.getElementById("rg-side").value = l.side;
    document.getElementById("rg-bone").value = l.bone;
    var rotation = l.axial_rotation || {deg: 0, type: "internal"};
    document.getElementById("rg-rotation").value = String(rotation.deg);
    document.getElementById("rg-rotation-type").value = rotation.type;
    ["ap", "lateral"].forEach(function (name) {
      var view = views[name], placed = l[name], el = view.el, c = placed.calibration;
      el.querySelector("[data-role=right]").value = placed.image_right;
      show(view, stored.radiographs[name]);
      el.querySelector("[data-role=calibration]").value = c.method;
      if (c.method === "pixel_spacing") {
        el.querySelector("[data-role=magnification]").value = String(c.magnification);
      } else {
        el.querySelector("[data-role=diameter]").value = String(c.diameter_mm);
        view.points.calibration = c.points_px;
      }
      LANDMARKS.forEach(function (m) {
        var value = placed[m[0] + "_px"];
        if (value && m[0] !== "calibration") view.points[m[0]] = m[1] === 2 ? value : [value];
      });
      draw(view);
    });
    schedule();
  }
  var stored = document.getElementById("rg-reopen");
  if (stored) reopen(JSON.parse(stored.textContent));

  window.gsfixatorRadiographs = {views: views, latest: function () { return latest; }};
})();
