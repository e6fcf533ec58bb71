// gyrofix web page: the live status from /events (server-sent events), the plots from /plot/*.svg.
// No library; every file comes from the daemon.
"use strict";
(function () {
  var STALE_S = 3;          // no event for this long: say so (the daemon sends one a second)
  var last = 0;             // when the last event arrived (ms)
  var lastDoc = null;
  var series = -1;          // the plotted series' generation last drawn
  var hours = 6;
  var lost = false;
  function $(id) { return document.getElementById(id); }
  function text(el, s) { if (el.textContent !== s) el.textContent = s; }
  function clear(el) { while (el.firstChild) el.removeChild(el.firstChild); }
  function div(cls, s) { var d = document.createElement("div"); d.className = cls; d.textContent = s; return d; }

  function fmt(v, f) { return v === null || v === undefined ? "-" : f(v); }
  function signed(v, d) { return (v >= 0 ? "+" : "") + v.toFixed(d); }
  function age(s) {
    if (s < 120) return s.toFixed(1) + " s";
    if (s < 7200) return (s / 60).toFixed(0) + " min";
    return (s / 3600).toFixed(1) + " h";
  }

  function show(doc) {
    var s = doc.status;
    lastDoc = doc;
    document.body.classList.remove("waiting");
    var v = $("verdict");
    v.className = "verdict " + doc.verdict.level;
    text($("verdict-text"), doc.verdict.text);
    var ul = $("reasons"); clear(ul);
    doc.verdict.reasons.slice(1).forEach(function (r) { var li = document.createElement("li"); li.textContent = r; ul.appendChild(li); });
    text($("v-source"), s.source + (s.emitting ? "" : " (NOT emitting)"));
    text($("v-correction"), fmt(s.correction, function (c) { return signed(c, 3) + "°"; }) + " ± " + fmt(s.uncertainty, function (u) { return u.toFixed(3) + "°"; }));
    text($("v-gps"), fmt(s.gps_age_s, age));
    text($("v-model"), s.model.form + " Θm " + fmt(s.model.theta_m, function (x) { return signed(x, 2) + "°"; }) + " Θi " + fmt(s.model.theta_i, function (x) { return signed(x, 2) + "°"; }));
    text($("v-lag"), s.lag_s.toFixed(3) + " s");
    var t = $("fields"); clear(t);
    doc.fields.forEach(function (f) {
      var tr = document.createElement("tr");
      var a = document.createElement("td"); a.textContent = f[0];
      var b = document.createElement("td"); b.textContent = f[1]; b.id = "f-" + f[0];
      tr.appendChild(a); tr.appendChild(b); t.appendChild(tr);
    });
    var ins = $("inputs"); clear(ins);
    doc.inputs.forEach(function (i) {
      var d = document.createElement("div");
      d.className = "input " + i.state; d.id = "in-" + i.name; d.dataset.state = i.state;
      i.lines.forEach(function (l) { d.appendChild(div("line", l)); });
      ins.appendChild(d);
    });
    var outs = $("outputs"); clear(outs);
    if (doc.outputs.length === 0) outs.appendChild(div("line", "(none configured)"));
    doc.outputs.forEach(function (o) { outs.appendChild(div("output line" + (o.trouble ? " trouble" : ""), o.line)); });
    text($("about"), "gyrofix " + s.version + ", up " + doc.uptime + ", status at " + s.at);
    document.body.dataset.at = s.at;
    if (doc.series !== series) { series = doc.series; plots(); }
  }

  function plots() {
    var imgs = document.querySelectorAll("img.plot");
    Array.prototype.forEach.call(imgs, function (img) {
      var url = "/plot/" + img.dataset.plot + ".svg?hours=" + hours + "&g=" + series;
      var pre = new Image();
      pre.onload = function () { img.src = url; };
      pre.src = url;
    });
  }

  function conn() {
    var c = $("conn");
    var silent = (Date.now() - last) / 1000;
    var stale = last > 0 && silent > STALE_S;
    if (lost || stale) {
      c.className = "conn " + (lost ? "lost" : "late");
      text(c, lost ? "connection to the daemon lost: reconnecting" : "no update from the daemon for " + silent.toFixed(0) + " s");
      document.body.classList.add("stale");
      var v = $("verdict");
      v.className = "verdict bad";
      text($("verdict-text"), "BAD: " + (lost ? "connection to the daemon lost" : "no update from the daemon for " + silent.toFixed(0) + " s") + ": the page cannot tell what goes to the ADCP");
    } else if (last > 0 && lastDoc) {
      var late = lastDoc.age_s > STALE_S;
      c.className = "conn " + (late ? "late" : "live");
      text(c, late ? "the daemon has published nothing for " + age(lastDoc.age_s) : "live, " + new Date(last).toISOString().slice(11, 19) + " UTC");
      document.body.classList.toggle("stale", late);
    }
  }

  function start() {
    var es = new EventSource("/events");
    es.onmessage = function (e) {
      var doc;
      try { doc = JSON.parse(e.data); } catch (x) { return; }
      last = Date.now(); lost = false;
      show(doc); conn();
    };
    es.onerror = function () { lost = true; conn(); };
    es.onopen = function () { lost = false; };
    setInterval(conn, 1000);
    Array.prototype.forEach.call(document.querySelectorAll(".windows button"), function (b) {
      b.addEventListener("click", function () {
        hours = parseInt(b.dataset.hours, 10);
        Array.prototype.forEach.call(document.querySelectorAll(".windows button"), function (o) { o.classList.toggle("on", o === b); });
        text($("window-h"), String(hours));
        plots();
      });
    });
    plots();
  }
  document.addEventListener("DOMContentLoaded", start);
})();
