// The AP and lateral views: the day slider and step buttons move the distal ring, its joints,
// the struts and the distal fragment along the plan's steps. The poses are the page's own JSON
// (service.web.views.scene); the projection is the server's: a point's drawn coordinates are
// its coordinates along each view's "across" and "down" unit vectors (mm, proximal ring frame).
(function () {
  "use strict";

  var RING_POINTS = 48;

  function dot(point, axis) {
    return point[0] * axis[0] + point[1] * axis[1] + point[2] * axis[2];
  }

  function project(point, view) {
    return [dot(point, view.across), dot(point, view.down)];
  }

  function fmt(value) {
    return value.toFixed(3);
  }

  function ringPoints(centre, u, v, view) {
    var out = [];
    for (var i = 0; i < RING_POINTS; i += 1) {
      var t = (2 * Math.PI * i) / RING_POINTS;
      var p = [0, 1, 2].map(function (a) {
        return centre[a] + Math.cos(t) * u[a] + Math.sin(t) * v[a];
      });
      var q = project(p, view);
      out.push(fmt(q[0]) + "," + fmt(q[1]));
    }
    return out.join(" ");
  }

  function setPoint(element, point) {
    element.setAttribute("cx", fmt(point[0]));
    element.setAttribute("cy", fmt(point[1]));
  }

  function setLine(element, from, to) {
    element.setAttribute("x1", fmt(from[0]));
    element.setAttribute("y1", fmt(from[1]));
    element.setAttribute("x2", fmt(to[0]));
    element.setAttribute("y2", fmt(to[1]));
  }

  function describe(pose, last) {
    var text = "Step " + pose.step + " of " + last;
    if (pose.step === 0) {
      text += ": set at mounting";
    } else {
      text += ", day " + pose.day;
      if (pose.slot > 1 || pose.slot === 0) {
        text += " adjustment " + pose.slot;
      }
      if (pose.date) {
        text += " (" + pose.date + ")";
      }
    }
    if (pose.readings && pose.readings.length) {
      text += "; readings " + pose.readings.map(function (reading, k) {
        return "strut " + (k + 1) + " " + reading;
      }).join(", ") + " mm";
    }
    if (pose.changes && pose.changes.length) {
      text += "; strut change before it: strut " + pose.changes.join(", ");
    }
    return text;
  }

  function setUp(block) {
    var holder = block.querySelector(".views");
    var source = document.getElementById(holder.getAttribute("data-poses"));
    var data = JSON.parse(source.textContent);
    var controls = block.querySelector(".slider");
    var slider = controls.querySelector(".day-slider");
    var readout = controls.querySelector(".readout");
    var last = data.poses.length - 1;
    var views = {};
    data.views.forEach(function (view) { views[view.name] = view; });
    var svgs = Array.prototype.slice.call(block.querySelectorAll("svg.fixator-view"));

    function show(index) {
      var i = Math.max(0, Math.min(last, index));
      var pose = data.poses[i];
      svgs.forEach(function (svg) {
        var view = views[svg.getAttribute("data-view")];
        setPoint(svg.querySelector(".distal-centre"), project(pose.centre, view));
        setPoint(svg.querySelector(".fragment-end"), project(pose.end, view));
        svg.querySelector(".distal-ring").setAttribute(
          "points", ringPoints(pose.centre, pose.u, pose.v, view));
        setLine(svg.querySelector(".distal-fragment"),
          project(pose.end, view), project(pose.far, view));
        var joints = svg.querySelectorAll(".distal-joints .joint");
        Array.prototype.forEach.call(joints, function (joint, k) {
          setPoint(joint, project(pose.joints[k], view));
        });
        var struts = svg.querySelectorAll(".strut");
        Array.prototype.forEach.call(struts, function (strut, k) {
          var ends = data.struts[k];
          setLine(strut, project(data.proximal.joints[ends[0]], view),
            project(pose.joints[ends[1]], view));
        });
        svg.setAttribute("data-step", String(i));
      });
      var text = describe(pose, last);
      slider.value = String(i);
      slider.setAttribute("aria-valuetext", text);
      readout.textContent = text;
      block.setAttribute("data-step", String(i));
    }

    slider.addEventListener("input", function () { show(Number(slider.value)); });
    controls.querySelector(".step-back").addEventListener("click", function () {
      show(Number(slider.value) - 1);
    });
    controls.querySelector(".step-forward").addEventListener("click", function () {
      show(Number(slider.value) + 1);
    });
    Array.prototype.forEach.call(controls.querySelectorAll(".go-to-step"), function (button) {
      button.addEventListener("click", function () {
        show(Number(button.getAttribute("data-step")));
      });
    });
    controls.hidden = false;
    show(0);
  }

  document.querySelectorAll(".views-block").forEach(setUp);
})();
