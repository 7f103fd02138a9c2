// The report's player (decoupled_rrr/report/player.py): the robot, its torques and phi, scrubbed in step.
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("pl-data").textContent);
  var NS = "http://www.w3.org/2000/svg", COL = ["#1f77b4", "#2ca02c", "#d62728"], SUB = "\u2081\u2082\u2083";
  var $ = function (id) { return document.getElementById(id); };
  var robot = $("pl-robot"), plots = $("pl-plots"), slider = $("pl-slider"), btn = $("pl-play");
  var speed = $("pl-speed"), out = $("pl-state");
  var P = null, F = 0, frame = 0, tNow = 0, playing = false, last = null, R = {}, Q = {};

  function el(parent, name, attrs, text) {
    var e = document.createElementNS(NS, name);
    for (var k in attrs) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    parent.appendChild(e);
    return e;
  }
  function num(x, d) {
    if (x === null) return "\u221e";
    var s = Math.abs(x) < 5e-13 ? "0" : String(Number(x.toPrecision(d || 3)));
    return s.charAt(0) === "-" ? "\u2212" + s.slice(1) : s;
  }
  function set(e, a) { for (var k in a) e.setAttribute(k, typeof a[k] === "number" ? a[k].toFixed(1) : a[k]); }

  // --- the robot ----------------------------------------------------------------------------
  var V = D.view, W = 360, S = W / Math.max(V[2] - V[0], V[3] - V[1]);
  var ox = (W - (V[2] - V[0]) * S) / 2, oy = (W - (V[3] - V[1]) * S) / 2;
  function X(x) { return ox + (x - V[0]) * S; }
  function Y(y) { return W - oy - (y - V[1]) * S; }
  function pt(f, k) { var i = 10 * f + 2 * k; return [P.p[i], P.p[i + 1]]; }  // k: A1 A2 A3 C B3

  function buildRobot() {
    robot.textContent = "";
    R.path = el(robot, "polyline", {"class": "pl-path"});
    R.prox = []; R.dist = []; R.joint = []; R.label = {};
    for (var i = 0; i < 3; i++) {
      R.prox.push(el(robot, "line", {"class": "pl-prox", "data-leg": i + 1}));
      R.dist.push(el(robot, "line", {"class": "pl-dist", "data-leg": i + 1}));
    }
    R.plat = el(robot, "line", {"class": "pl-plat", id: "pl-platform"});
    R.align = el(robot, "line", {"class": "pl-align", id: "pl-align"});  // over the links it runs along
    R.olab = D.base.map(function (o, i) {
      var x = X(o[0]), y = Y(o[1]);
      el(robot, "polygon", {"class": "pl-base", points: [x, y - 7, x - 7, y + 6, x + 7, y + 6].join(" ")});
      return el(robot, "text", {"class": "pl-lab", "text-anchor": "middle", "data-point": "O" + (i + 1)}, "O" + SUB[i]);
    });
    ["A1", "A2", "A3", "C", "B3"].forEach(function (name, k) {
      R.joint.push(el(robot, "circle", {"class": "pl-joint", r: 4, "data-point": name}));
      R.label[k] = el(robot, "text", {"class": "pl-lab", "text-anchor": "middle", "data-point": name},
                      name.charAt(0) + (name.length > 1 ? SUB[+name.charAt(1) - 1] : ""));
    });
    R.title = el(robot, "text", {"class": "pl-title", x: 6, y: 16});
    R.badge = el(robot, "text", {"class": "pl-badge", x: W - 6, y: 16, "text-anchor": "end"});
    var b3 = [];
    for (var f = 0; f < F; f++) { var p = pt(f, 4); b3.push(X(p[0]).toFixed(1) + "," + Y(p[1]).toFixed(1)); }
    R.path.setAttribute("points", b3.join(" "));
  }

  function drawRobot(f) {
    var A = [pt(f, 0), pt(f, 1), pt(f, 2)], C = pt(f, 3), B3 = pt(f, 4), B = [C, C, B3];
    var ends = [A[0], A[1], A[2], C, B3], nb = [[D.base[0], C], [D.base[1], C], [D.base[2], B3], [A[0], A[1], B3], [C, A[2]]];
    for (var i = 0; i < 3; i++) {
      set(R.prox[i], {x1: X(D.base[i][0]), y1: Y(D.base[i][1]), x2: X(A[i][0]), y2: Y(A[i][1])});
      set(R.dist[i], {x1: X(A[i][0]), y1: Y(A[i][1]), x2: X(B[i][0]), y2: Y(B[i][1])});
    }
    set(R.plat, {x1: X(C[0]), y1: Y(C[1]), x2: X(B3[0]), y2: Y(B3[1])});
    ends.forEach(function (p, k) {  // each label away from the links that meet at its point
      var vx = 0, vy = 0, first = null;
      nb[k].forEach(function (q) {
        var ux = p[0] - q[0], uy = p[1] - q[1], m = Math.hypot(ux, uy) || 1;
        vx += ux / m; vy += uy / m; if (!first) first = [ux / m, uy / m];
      });
      if (Math.hypot(vx, vy) < 0.6) { vx = -first[1]; vy = first[0]; if (vy < 0) { vx = -vx; vy = -vy; } }  // aligned: beside
      var n = Math.hypot(vx, vy) || 1;
      set(R.joint[k], {cx: X(p[0]), cy: Y(p[1])});
      set(R.label[k], {x: X(p[0]) + 14 * vx / n, y: Y(p[1]) - 14 * vy / n + 4});
    });
    D.base.forEach(function (o, i) {  // below the base, away from its link
      var vx = o[0] - A[i][0], vy = Math.min(o[1] - A[i][1], 0), n = Math.hypot(vx, vy) || 1;
      set(R.olab[i], {x: X(o[0]) + 16 * vx / n, y: Y(o[1]) - 16 * vy / n + 5});
    });
    // the line of A3, C and B3, drawn through all three (visible at a singular configuration)
    var ux = B3[0] - A[2][0], uy = B3[1] - A[2][1], L = Math.hypot(ux, uy);
    var sC = ((C[0] - A[2][0]) * ux + (C[1] - A[2][1]) * uy) / (L * L);
    var lo = Math.min(0, sC) - 0.08, hi = Math.max(1, sC) + 0.08;
    set(R.align, {x1: X(A[2][0] + lo * ux), y1: Y(A[2][1] + lo * uy), x2: X(A[2][0] + hi * ux), y2: Y(A[2][1] + hi * uy)});
  }

  // --- the plots ----------------------------------------------------------------------------
  var PW = 520, L0 = 54, R0 = 510, TAU = [22, 196], PHI = [232, 326];
  function ticks(lo, hi, n) {
    var raw = (hi - lo) / n, mag = Math.pow(10, Math.floor(Math.log10(raw))), st = mag;
    [1, 2, 2.5, 5, 10].some(function (m) { st = m * mag; return st >= raw; });
    var out = [];
    for (var v = Math.ceil(lo / st) * st; v <= hi + 1e-9; v += st) out.push(Math.abs(v) < 1e-9 ? 0 : v);
    return out;
  }
  function panel(box, lo, hi, name, xlabels) {
    var g = el(plots, "g", {"class": "pl-panel"}), T = P.t[F - 1];
    var sy = function (v) { return box[1] - (v - lo) / (hi - lo) * (box[1] - box[0]); };
    el(g, "rect", {"class": "pl-frame", x: L0, y: box[0], width: R0 - L0, height: box[1] - box[0]});
    ticks(lo, hi, 4).forEach(function (v) {
      el(g, "line", {"class": "pl-grid", x1: L0, x2: R0, y1: sy(v), y2: sy(v)});
      el(g, "text", {"class": "pl-tick", x: L0 - 4, y: sy(v) + 3, "text-anchor": "end"}, num(v));
    });
    ticks(0, T, 6).forEach(function (v) {
      el(g, "line", {"class": "pl-grid", x1: tx(v), x2: tx(v), y1: box[0], y2: box[1]});
      if (xlabels) el(g, "text", {"class": "pl-tick", x: tx(v), y: box[1] + 13, "text-anchor": "middle"}, num(v));
    });
    el(g, "text", {"class": "pl-axis", x: 12, y: (box[0] + box[1]) / 2, "text-anchor": "middle",
                   transform: "rotate(-90 12 " + (box[0] + box[1]) / 2 + ")"}, name);
    P.ts.forEach(function (t, k) {
      el(g, "line", {"class": "pl-sing", x1: tx(t), x2: tx(t), y1: box[0], y2: box[1]});
      el(g, "text", {"class": "pl-tick", x: tx(t) - 3, y: box[0] + 10, "text-anchor": "end"}, "\u03c6s" + (k + 1));
    });
    return {g: g, y: sy, lo: lo, hi: hi, box: box};
  }
  function tx(t) { return L0 + t / P.t[F - 1] * (R0 - L0); }
  function curve(pn, value, cls, color) {
    var d = "", pen = false;
    for (var f = 0; f < F; f++) {
      var v = value(f);
      if (v === null) { pen = false; v = pn.hi; }
      v = Math.max(pn.lo, Math.min(pn.hi, v));
      d += (pen ? "L" : "M") + tx(P.t[f]).toFixed(1) + " " + pn.y(v).toFixed(1);
      pen = value(f) !== null;
    }
    return el(pn.g, "path", {"class": cls, d: d, stroke: color});
  }
  function buildPlots() {
    plots.textContent = "";
    var lim = P.taulim, lo = -lim, hi = lim;
    if (!P.unbounded) {
      lo = Math.min.apply(null, P.tau); hi = Math.max.apply(null, P.tau);
      var pad = 0.08 * (hi - lo); lo -= pad; hi += pad;
    }
    Q.tau = panel(TAU, lo, hi, "\u03c4 (N m)", false);
    var phiLo = Math.min.apply(null, P.phi), phiHi = Math.max.apply(null, P.phi);
    Q.phi = panel(PHI, phiLo - 10, phiHi + 10, "\u03c6 (deg)", true);
    el(plots, "text", {"class": "pl-axis", x: (L0 + R0) / 2, y: PHI[1] + 28, "text-anchor": "middle"}, "t (s)");
    P.phis.forEach(function (v) { el(Q.phi.g, "line", {"class": "pl-grid pl-phis", x1: L0, x2: R0, y1: Q.phi.y(v), y2: Q.phi.y(v)}); });
    for (var i = 0; i < 3; i++) {
      (function (i) { curve(Q.tau, function (f) { return P.tau[3 * f + i]; }, "pl-curve", COL[i]); })(i);
      el(plots, "text", {"class": "pl-key", x: R0 - 100 + 34 * i, y: TAU[0] - 6, style: "fill:" + COL[i]}, "\u03c4" + SUB[i]);
    }
    curve(Q.phi, function (f) { return P.phi[f]; }, "pl-curve", "#9467bd");
    if (P.unbounded) el(plots, "text", {"class": "pl-note", x: L0, y: TAU[0] - 6}, "axis clipped: |\u03c4| \u2192 \u221e at \u03c6s1, \u03c6s2");
    Q.cursor = el(plots, "line", {"class": "pl-cursor", id: "pl-cursor", y1: TAU[0], y2: PHI[1]});
    Q.dots = [0, 1, 2].map(function (i) { return el(plots, "circle", {"class": "pl-dot", r: 3.5, fill: COL[i]}); });
    Q.dots.push(el(plots, "circle", {"class": "pl-dot", r: 3.5, fill: "#9467bd"}));
  }
  function drawPlots(f) {
    var x = tx(P.t[f]);
    set(Q.cursor, {x1: x, x2: x});
    for (var i = 0; i < 3; i++) {
      var v = P.tau[3 * f + i];
      v = v === null ? Q.tau.hi : Math.max(Q.tau.lo, Math.min(Q.tau.hi, v));
      set(Q.dots[i], {cx: x, cy: Q.tau.y(v)});
    }
    set(Q.dots[3], {cx: x, cy: Q.phi.y(P.phi[f])});
  }

  // --- state and controls -------------------------------------------------------------------
  function show(f) {
    frame = Math.max(0, Math.min(F - 1, f));
    var t = P.t[frame], k = P.sing.indexOf(frame), near = P.ts.some(function (s) { return Math.abs(s - t) < 0.012; });
    drawRobot(frame); drawPlots(frame);
    slider.value = frame;
    robot.setAttribute("data-frame", frame); robot.setAttribute("data-t", t);
    robot.setAttribute("data-singular", k >= 0 ? "1" : "0");
    robot.classList.toggle("singular", k >= 0); robot.classList.toggle("near", near && k < 0);
    R.title.textContent = "t = " + t.toFixed(3) + " s   \u03c6 = " + P.phi[frame].toFixed(1) + "\u00b0";
    R.badge.textContent = k >= 0 ? "\u03c6s" + (k + 1) + ": A\u2083, C, B\u2083 aligned" : (near ? "near a singularity" : "");
    var taus = [0, 1, 2].map(function (i) { return "\u03c4" + SUB[i] + " = " + num(P.tau[3 * frame + i]); }).join(", ");
    out.textContent = P.label + ": t = " + t.toFixed(3) + " s, \u03c6 = " + P.phi[frame].toFixed(2) + "\u00b0, q\u2081\u2083 = " +
      num(P.q13[frame], 4) + "\u00b0, " + taus + " N m" +
      (k >= 0 ? ". Singular configuration \u03c6s" + (k + 1) + ": A\u2083, C and B\u2083 aligned." : "");
  }
  function frameAt(t) {
    var lo = 0, hi = F - 1;
    while (lo < hi) { var m = (lo + hi + 1) >> 1; if (P.t[m] <= t + 1e-9) lo = m; else hi = m - 1; }
    return lo;
  }
  function choose(key) {
    var t = P ? P.t[frame] : 0;
    P = D.plans.filter(function (p) { return p.key === key; })[0] || D.plans[0];
    F = P.t.length;
    slider.max = F - 1;
    robot.setAttribute("data-plan", P.key);
    buildRobot(); buildPlots();
    tNow = Math.min(t, P.t[F - 1]);
    show(frameAt(tNow));
  }
  function setPlaying(on) {
    playing = on; last = null;
    btn.textContent = on ? "\u275a\u275a pause" : "\u25b6 play";
    btn.setAttribute("aria-pressed", on ? "true" : "false");
    if (on) requestAnimationFrame(tick);
  }
  function tick(now) {
    if (!playing) return;
    if (last !== null) {
      tNow += (now - last) / 1000 * parseFloat(speed.value);
      if (tNow >= P.t[F - 1]) { tNow = P.t[F - 1]; show(F - 1); setPlaying(false); return; }
      show(frameAt(tNow));
    }
    last = now;
    requestAnimationFrame(tick);
  }
  btn.addEventListener("click", function () {
    if (!playing && frame >= F - 1) tNow = 0;
    setPlaying(!playing);
  });
  slider.addEventListener("input", function () { setPlaying(false); show(+slider.value); tNow = P.t[frame]; });
  Array.prototype.forEach.call(document.querySelectorAll("input[name=pl-plan]"), function (r) {
    r.checked = r.value === D.selected;
    r.addEventListener("change", function () { if (r.checked) choose(r.value); });
  });
  function scrub(ev) {
    var box = plots.getBoundingClientRect(), x = (ev.clientX - box.left) / box.width * PW;
    var t = Math.max(0, Math.min(1, (x - L0) / (R0 - L0))) * P.t[F - 1];
    setPlaying(false);
    var f = frameAt(t);
    if (f < F - 1 && P.t[f + 1] - t < t - P.t[f]) f += 1;
    show(f); tNow = P.t[frame];
  }
  plots.addEventListener("pointerdown", function (ev) { scrub(ev); plots.setPointerCapture(ev.pointerId); });
  plots.addEventListener("pointermove", function (ev) { if (ev.buttons) scrub(ev); });
  document.getElementById("player").classList.add("ready");
  choose(D.selected);
})();
