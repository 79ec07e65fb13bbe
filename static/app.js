// Share links select themselves on click (no inline handlers: the CSP forbids them).
document.addEventListener("click", function (e) {
  var t = e.target;
  if (t && t.classList && t.classList.contains("select-all")) t.select();
});
// Live progress on the preview page: server-sent events, falling back to polling the JSON API.
(function () {
  var el = document.getElementById("player");
  if (!el) return;
  var state = el.dataset.state;
  if (state === "done" || state === "failed") return;
  var id = el.dataset.greeting;
  var bar = document.getElementById("bar"), pct = document.getElementById("pct");
  function show(p) {
    var v = Math.round(p * 100);
    if (bar) bar.value = v;
    if (pct) pct.textContent = v + "%";
  }
  function finish() { window.location.reload(); }
  function poll() {
    fetch("/api/v1/greetings/" + id).then(function (r) { return r.json(); }).then(function (j) {
      show(j.progress || 0);
      if (j.state === "done" || j.state === "failed") finish(); else setTimeout(poll, 1000);
    }).catch(function () { setTimeout(poll, 2000); });
  }
  if (!window.EventSource) { poll(); return; }
  var es = new EventSource("/greetings/" + id + "/events");
  es.addEventListener("progress", function (e) {
    var j = JSON.parse(e.data);
    show(j.progress);
    if (j.state === "done" || j.state === "failed") { es.close(); finish(); }
  });
  es.onerror = function () { es.close(); poll(); };
})();
