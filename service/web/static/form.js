// The planning form: shows the fields of the option chosen in each section's choice (the
// frame as ring triangles or six joints, the deformity in clinical terms or as the paper's
// measurements) and of the mounting case chosen; the others are hidden and not sent. It also
// brings the error summary into focus (unless the form focuses its first error itself, as the
// check-up form does). Without script every field is shown, and the service reads only the
// options chosen.
(function () {
  "use strict";

  var form = document.querySelector("form.plan-form");
  if (!form) {
    return;
  }

  function setEnabled(element, enabled) {
    element.hidden = !enabled;
    element.querySelectorAll("input, select, textarea").forEach(function (input) {
      input.disabled = !enabled;
    });
  }

  function checked(name) {
    var input = form.querySelector('input[name="' + name + '"]:checked');
    return input ? input.value : null;
  }

  var choices = [];
  form.querySelectorAll("[data-choice]").forEach(function (group) {
    var name = group.getAttribute("data-choice");
    if (choices.indexOf(name) < 0) {
      choices.push(name);
    }
  });

  function update() {
    form.querySelectorAll("[data-choice]").forEach(function (group) {
      var chosen = checked(group.getAttribute("data-choice"));
      setEnabled(group, chosen === null || group.getAttribute("data-when") === chosen);
    });
    var mountingCase = checked("/mounting_case");
    form.querySelectorAll("[data-cases]").forEach(function (field) {
      var cases = field.getAttribute("data-cases").split(" ");
      // a field of an option not chosen stays off whatever the mounting case
      var shown = field.closest("[data-choice][hidden]") === null;
      setEnabled(field, shown && (mountingCase === null || cases.indexOf(mountingCase) >= 0));
    });
  }

  form.addEventListener("change", function (event) {
    var name = event.target && event.target.name;
    if (choices.indexOf(name) >= 0 || name === "/mounting_case") {
      update();
    }
  });
  update();

  // a field focused under the sticky Preview/Create bar is brought above it (scroll-padding
  // covers most fields; a date field's parts are scrolled to without it)
  var bar = form.querySelector(".form-actions");
  form.addEventListener("focusin", function (event) {
    var target = event.target;
    if (!bar || bar.contains(target) || !target.getBoundingClientRect) {
      return;
    }
    var box = target.getBoundingClientRect();
    if (box.bottom > bar.getBoundingClientRect().top || box.top < 0) {
      target.scrollIntoView({ block: "center" });
    }
  });

  var summary = document.getElementById("error-summary");
  var preview = document.getElementById("preview");
  if (summary && form.getAttribute("data-focus") !== "first-error") {
    summary.focus();
  } else if (preview) {
    // after Preview the page comes back with the result below the form: show it
    var heading = preview.querySelector("h2");
    heading.setAttribute("tabindex", "-1");
    heading.focus();
    preview.scrollIntoView({ block: "start" });
  }
})();
