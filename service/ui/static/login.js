// The sign-in page: say why we are back here (a wrong key, a sign-out).
"use strict";
(function () {
  const params = new URLSearchParams(window.location.search);
  const message = document.getElementById("message");
  if (params.get("error") === "invalid") {
    message.textContent = "That API key is not valid (unknown, mistyped or revoked).";
    message.className = "status error";
  } else if (params.get("signed_out")) {
    message.textContent = "You are signed out.";
  }
  document.getElementById("api_key").focus();
})();
