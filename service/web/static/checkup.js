// The check-up form: after a refused post, the focus goes to the first field in error (its
// label and error are read with it), or to the error summary when the error is the form's.
(function () {
  "use strict";

  var form = document.getElementById("checkup-form");
  if (!form) {
    return;
  }
  var first = form.querySelector('[aria-invalid="true"]');
  var summary = document.getElementById("error-summary");
  if (first) {
    first.focus();
  } else if (summary) {
    summary.focus();
  }
})();
