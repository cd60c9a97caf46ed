// The attitude replay of `estc view` (runtime/src/view/): a canvas-2D renderer of its
// own (painter's algorithm, flat shading) drawing an airframe in NED axes at the
// estimate's attitude and the truth's as a translucent ghost, with play/pause, a time
// slider and a speed selector.
//
// Conventions (MODEL.md): NED world, FRD body, q = [q0, q1, q2, q3] scalar first, and
// C(q) rotates a free vector from NED into body axes, so a body vector v is drawn at
// C(q)ᵀ v. Roll, pitch and yaw are the 3-2-1 Euler angles of C(q).
//
// URL fragment (read at load and on every change), e.g. `view.html#t=12.5&paused`:
//   t=SECONDS   seek to that time          paused     do not play
//   slider=K    set the slider to frame K and fire its `input` event, as a user would
//   speed=X     playback speed              truth=0    hide the ghost
//   az=DEG, el=DEG, dist=D                  the camera (azimuth from north, elevation)
//   shot        the canvas alone, full window (for screenshots)
//   probe       hash the canvas pixels after each draw (`data-canvas-hash`)
// `#status` mirrors what was last drawn in `data-` attributes and `window.viewer` gives
// the state and the controls to scripts; scripts/view-check.sh reads both.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const status = $("status");
  let errorCount = 0;
  window.addEventListener("error", (e) => {
    errorCount += 1;
    status.dataset.errors = String(errorCount);
    $("error").hidden = false;
    $("error").textContent = "error: " + e.message;
  });

  const data = JSON.parse($("view-data").textContent);
  const N = data.frames;
  const DEG = 180 / Math.PI;
  // The attitude's σ columns, and whether they are δθ's (an error-state filter).
  const SD_COLUMNS = data.sdColumns === null ? [] : data.sdColumns;
  const ROTATION = data.sdKind === "rotation";

  // ---- quaternions and rotations -------------------------------------------------

  function frameQuat(flat, k) {
    if (flat === null || flat[4 * k] === null) return null;
    return [flat[4 * k], flat[4 * k + 1], flat[4 * k + 2], flat[4 * k + 3]];
  }

  function dot4(a, b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  }

  function normalize4(q) {
    const n = Math.sqrt(dot4(q, q));
    return n > 0 ? q.map((x) => x / n) : [1, 0, 0, 0];
  }

  // Normalised linear interpolation from a to b (b's sign taken nearest to a).
  function nlerp(a, b, w) {
    const s = dot4(a, b) < 0 ? -1 : 1;
    return normalize4(a.map((x, i) => x + (s * b[i] - x) * w));
  }

  // C(q) of MODEL.md: NED to body, rows are the body axes in NED.
  function dcm(q) {
    const [a, b, c, d] = q;
    return [
      [a * a + b * b - c * c - d * d, 2 * (b * c + a * d), 2 * (b * d - a * c)],
      [2 * (b * c - a * d), a * a - b * b + c * c - d * d, 2 * (c * d + a * b)],
      [2 * (b * d + a * c), 2 * (c * d - a * b), a * a - b * b - c * c + d * d],
    ];
  }

  // A body vector in NED: C(q)ᵀ v.
  function toNed(C, v) {
    return [0, 1, 2].map((j) => C[0][j] * v[0] + C[1][j] * v[1] + C[2][j] * v[2]);
  }

  // [roll, pitch, yaw] in degrees: C = R1(roll) R2(pitch) R3(yaw).
  function euler(q) {
    const C = dcm(q);
    const s = Math.max(-1, Math.min(1, -C[0][2]));
    return [Math.atan2(C[1][2], C[2][2]) * DEG, Math.asin(s) * DEG,
      Math.atan2(C[0][1], C[0][0]) * DEG];
  }

  // The rotation angle between two attitudes [°].
  function angleBetween(a, b) {
    return 2 * Math.acos(Math.min(1, Math.abs(dot4(a, b)))) * DEG;
  }

  // ---- the data at a time --------------------------------------------------------

  // The last frame at or before t (0 before the first).
  function frameAt(t) {
    let lo = 0;
    let hi = N - 1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (data.t[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
  }

  function interp(flat, k, w) {
    const a = frameQuat(flat, k);
    const b = k + 1 < N ? frameQuat(flat, k + 1) : null;
    if (a === null || b === null || w <= 0) return a === null ? b : a;
    return nlerp(a, b, w);
  }

  // The estimate, truth and σ at time t, interpolated between frames.
  function sample(t) {
    const k = frameAt(t);
    const span = k + 1 < N ? data.t[k + 1] - data.t[k] : 0;
    const w = span > 0 ? Math.max(0, Math.min(1, (t - data.t[k]) / span)) : 0;
    const sd = data.sd === null ? null : SD_COLUMNS.map((_, i) => data.sd[SD_COLUMNS.length * k + i]);
    return { k, q: interp(data.q, k, w), truth: interp(data.truth, k, w), sd };
  }

  // ---- the airframe --------------------------------------------------------------

  const COLORS = {
    nose: [224, 72, 60], top: [196, 202, 210], belly: [74, 123, 216],
    right: [63, 185, 80], left: [214, 218, 224], fin: [170, 178, 190],
  };

  // Faces in body axes (x forward, y right, z down): { pts, front, back, normal }, where
  // `front` shows when the side `normal` points to faces the camera (closed parts have
  // one colour both sides).
  function airframe() {
    const faces = [];
    const add = (pts, front, back, normal) => faces.push({ pts, front, back: back || front, normal });
    const ring = (x, r) => [[x, 0, -r], [x, r, 0], [x, 0, r], [x, -r, 0]];
    const rings = [ring(0.55, 0.16), ring(-0.3, 0.16), ring(-0.95, 0.05)];
    const tip = [1.05, 0, 0];
    for (let i = 0; i < 4; i++) {
      const j = (i + 1) % 4;
      const lower = i === 1 || i === 2; // the faces from the side ring points to the bottom
      add([tip, rings[0][i], rings[0][j]], COLORS.nose);
      for (let s = 0; s + 1 < rings.length; s++) {
        add([rings[s][i], rings[s + 1][i], rings[s + 1][j], rings[s][j]],
          lower ? COLORS.belly : COLORS.top);
      }
    }
    add(rings[2], COLORS.top);
    const up = [0, 0, -1];
    add([[0.25, 0.12, 0], [0.0, 1.1, 0], [-0.25, 1.1, 0], [-0.3, 0.12, 0]], COLORS.right, COLORS.belly, up);
    add([[0.25, -0.12, 0], [0.0, -1.1, 0], [-0.25, -1.1, 0], [-0.3, -0.12, 0]], COLORS.left, COLORS.belly, up);
    add([[-0.65, 0.04, 0], [-0.85, 0.45, 0], [-0.97, 0.45, 0], [-0.95, 0.04, 0]], COLORS.top, COLORS.belly, up);
    add([[-0.65, -0.04, 0], [-0.85, -0.45, 0], [-0.97, -0.45, 0], [-0.95, -0.04, 0]], COLORS.top, COLORS.belly, up);
    add([[-0.55, 0, -0.1], [-0.9, 0, -0.55], [-1.0, 0, -0.55], [-0.95, 0, -0.03]], COLORS.fin);
    return faces;
  }

  const MESH = airframe();

  // ---- vectors, camera, projection -----------------------------------------------

  const sub3 = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const dot3 = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
    a[0] * b[1] - a[1] * b[0]];
  const unit3 = (a) => { const n = Math.hypot(a[0], a[1], a[2]); return a.map((x) => x / n); };

  const CAMERA = { az: 50, el: 20, dist: 7 };
  const cam = Object.assign({}, CAMERA);
  const LIGHT = unit3([-0.4, -0.3, -1]); // towards the light: above, south-west

  // The camera basis: f looks at the origin from az (from north, towards east) and el
  // (above the horizon); r is screen right, u screen up (NED: up is −z).
  function camera(w, h) {
    const az = cam.az / DEG;
    const el = cam.el / DEG;
    const f = [Math.cos(el) * Math.cos(az), Math.cos(el) * Math.sin(az), Math.sin(el)];
    const r = unit3(cross(f, [0, 0, -1]));
    const u = cross(r, f);
    const eye = f.map((x) => -x * cam.dist);
    return { f, r, u, eye, cx: w / 2, cy: h / 2, focal: 1.9 * Math.min(w, h) };
  }

  // A NED point on the screen: [x, y, depth].
  function project(c, p) {
    const rel = sub3(p, c.eye);
    const depth = Math.max(0.1, dot3(rel, c.f));
    const s = c.focal / depth;
    return [c.cx + dot3(rel, c.r) * s, c.cy - dot3(rel, c.u) * s, depth];
  }

  // ---- drawing -------------------------------------------------------------------

  const canvas = $("view");
  // With `probe` the pixels are read back after every draw: say so to the browser.
  const ctx = canvas.getContext("2d", { willReadFrequently: /(^#|&)probe(&|$)/.test(location.hash) });

  // The canvas's size in CSS pixels; its backing store follows the layout and the
  // device pixel ratio (reallocated only when they change).
  function resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, canvas.clientWidth);
    const h = Math.max(1, canvas.clientHeight);
    const [bw, bh] = [Math.round(w * dpr), Math.round(h * dpr)];
    if (canvas.width !== bw || canvas.height !== bh) {
      canvas.width = bw;
      canvas.height = bh;
    }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return [w, h];
  }

  function line(c, a, b, style, width) {
    const p = project(c, a);
    const q = project(c, b);
    ctx.strokeStyle = style;
    ctx.lineWidth = width;
    ctx.beginPath();
    ctx.moveTo(p[0], p[1]);
    ctx.lineTo(q[0], q[1]);
    ctx.stroke();
  }

  function drawGround(c) {
    for (let i = -4; i <= 4; i++) {
      const style = i === 0 ? "rgba(160,170,185,0.45)" : "rgba(120,130,145,0.25)";
      line(c, [i, -4, 1.5], [i, 4, 1.5], style, 1);
      line(c, [-4, i, 1.5], [4, i, 1.5], style, 1);
    }
  }

  const AXES = [["N", [1, 0, 0], "#e0483c"], ["E", [0, 1, 0], "#3fb950"], ["D", [0, 0, 1], "#4a7bd8"]];

  function drawAxes(c) {
    for (const [, v, color] of AXES) line(c, [0, 0, 0], v.map((x) => 2.3 * x), color, 2);
  }

  function drawAxisLabels(c) {
    ctx.font = "bold 14px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    for (const [name, v, color] of AXES) {
      const p = project(c, v.map((x) => 2.55 * x));
      ctx.fillStyle = color;
      ctx.fillText(name, p[0], p[1]);
    }
  }

  // The faces of the airframe at attitude q, on the screen, farthest first.
  function placedFaces(c, q) {
    const C = dcm(q);
    const placed = MESH.map((face) => {
      const world = face.pts.map((p) => toNed(C, p));
      const centre = world.reduce((s, p) => [s[0] + p[0], s[1] + p[1], s[2] + p[2]], [0, 0, 0])
        .map((x) => x / world.length);
      let n = face.normal ? toNed(C, face.normal)
        : unit3(cross(sub3(world[1], world[0]), sub3(world[2], world[0])));
      const toEye = sub3(c.eye, centre);
      const front = dot3(n, toEye) >= 0;
      if (!front) n = n.map((x) => -x);
      const screen = world.map((p) => project(c, p));
      const depth = screen.reduce((s, p) => s + p[2], 0) / screen.length;
      return { screen, depth, color: front ? face.front : face.back, n };
    });
    return placed.sort((a, b) => b.depth - a.depth);
  }

  function path(screen) {
    ctx.beginPath();
    ctx.moveTo(screen[0][0], screen[0][1]);
    for (const p of screen.slice(1)) ctx.lineTo(p[0], p[1]);
    ctx.closePath();
  }

  function drawAirframe(c, q) {
    ctx.lineJoin = "round";
    for (const f of placedFaces(c, q)) {
      const shade = 0.35 + 0.65 * Math.max(0, dot3(f.n, LIGHT));
      const [r, g, b] = f.color.map((x) => Math.round(x * shade));
      path(f.screen);
      ctx.fillStyle = `rgb(${r},${g},${b})`;
      ctx.fill();
      ctx.strokeStyle = `rgb(${r},${g},${b})`;
      ctx.lineWidth = 0.8;
      ctx.stroke();
    }
  }

  function drawGhost(c, q) {
    ctx.lineJoin = "round";
    for (const f of placedFaces(c, q)) {
      path(f.screen);
      ctx.fillStyle = "rgba(134,220,255,0.16)";
      ctx.fill();
      ctx.strokeStyle = "rgba(150,228,255,0.75)";
      ctx.lineWidth = 1;
      ctx.stroke();
    }
  }

  // FNV-1a of the canvas pixels (only with `probe`: reading them back is slow).
  function canvasHash() {
    const px = ctx.getImageData(0, 0, canvas.width, canvas.height).data;
    let h = 0x811c9dc5;
    for (let i = 0; i < px.length; i++) {
      h ^= px[i];
      h = Math.imul(h, 0x01000193);
    }
    return (h >>> 0).toString(16).padStart(8, "0");
  }

  // ---- the state and the panel ---------------------------------------------------

  const state = { t: data.t[0], playing: true, speed: 1, showTruth: data.truth !== null,
    probe: false, source: "load", last: null };

  // Degrees to 0.01° (no "-0.00").
  const fmtDeg = (x) => (x === null ? "—" : (Math.abs(x) < 0.005 ? 0 : x).toFixed(2) + "°");
  const fmt3 = (v) => v.map((x) => x.toFixed(4)).join(",");

  function showAngles(prefix, q) {
    const e = q === null ? [null, null, null] : euler(q);
    ["roll", "pitch", "yaw"].forEach((n, i) => { $(prefix + n).textContent = fmtDeg(e[i]); });
    return e;
  }

  // A σ as the panel shows it: δθ's in degrees, a quaternion component's as a number.
  const fmtSd = (x) => (x === null ? "—" : ROTATION ? fmtDeg(x * DEG) : x.toPrecision(3));

  function showSd(sd) {
    if (sd === null) return;
    sd.forEach((x, i) => { $("sd-" + i).textContent = fmtSd(x); });
    const finite = sd.every((x) => x !== null);
    // RMS rotation error to first order: √(Σ var δθ), or 2√(Σ var q_i) (δθ ≈ 2 q_v).
    const rms = Math.sqrt(sd.reduce((s, x) => s + x * x, 0));
    const bound = finite ? (ROTATION ? 1 : 2) * rms * DEG : null;
    $("sd-att").textContent = "attitude σ ≤ " + fmtDeg(bound);
    status.dataset.sd = finite ? sd.map((x) => x.toPrecision(4)).join(",") : "";
    status.dataset.sdKind = data.sdKind === null ? "" : data.sdKind;
    status.dataset.sdBoundDeg = bound === null ? "" : bound.toFixed(4);
  }

  function showTime(s) {
    const last = data.t[N - 1];
    $("time").textContent = `t = ${state.t.toFixed(2)} s of ${last.toFixed(2)} s · frame ${s.k + 1} of ${N}`;
  }

  // The panel and #status for sample s (the estimate drawn at s.q).
  function report(s, truthShown) {
    showTime(s);
    const e = showAngles("est-", s.q);
    const te = showAngles("truth-", s.truth);
    const err = s.truth === null ? null : angleBetween(s.q, s.truth);
    $("error-angle").textContent = data.truth === null ? "" : "error (rotation angle): " + fmtDeg(err);
    showSd(s.sd);
    const C = dcm(s.q);
    Object.assign(status.dataset, {
      t: state.t.toFixed(6), frame: String(s.k), frames: String(N),
      playing: String(state.playing), speed: String(state.speed), source: state.source,
      slider: $("slider").value, q: s.q.map((x) => x.toFixed(6)).join(","),
      roll: e[0].toFixed(3), pitch: e[1].toFixed(3), yaw: e[2].toFixed(3),
      nose: fmt3(toNed(C, [1, 0, 0])), rightWing: fmt3(toNed(C, [0, 1, 0])),
      belly: fmt3(toNed(C, [0, 0, 1])), truthShown: String(truthShown),
      truthRoll: s.truth === null ? "" : te[0].toFixed(3),
      truthPitch: s.truth === null ? "" : te[1].toFixed(3),
      truthYaw: s.truth === null ? "" : te[2].toFixed(3),
      errorDeg: err === null ? "" : err.toFixed(3), errors: String(errorCount),
    });
  }

  function draw() {
    const [w, h] = resize();
    const c = camera(w, h);
    const s = sample(state.t);
    ctx.fillStyle = "#161b24";
    ctx.fillRect(0, 0, w, h);
    drawGround(c);
    drawAxes(c);
    drawAirframe(c, s.q);
    const truthShown = state.showTruth && s.truth !== null;
    if (truthShown) drawGhost(c, s.truth);
    drawAxisLabels(c);
    $("slider").value = String(s.k);
    report(s, truthShown);
    status.dataset.canvasHash = state.probe ? canvasHash() : "";
  }

  // ---- controls ------------------------------------------------------------------

  let dirty = true;
  const redraw = () => { dirty = true; };

  function setTime(t, source) {
    state.t = Math.max(data.t[0], Math.min(data.t[N - 1], t));
    state.source = source;
    redraw();
  }

  function setPlaying(on) {
    if (on && state.t >= data.t[N - 1]) state.t = data.t[0];
    state.playing = on;
    state.last = null;
    $("play").textContent = on ? "Pause" : "Play";
    redraw();
  }

  function setSpeed(x) {
    if (!(x > 0)) return;
    state.speed = x;
    const sel = $("speed");
    if (![...sel.options].some((o) => Number(o.value) === x)) sel.add(new Option(x + "×", String(x)));
    sel.value = String(x);
    redraw();
  }

  function wireControls() {
    const slider = $("slider");
    slider.max = String(N - 1);
    slider.addEventListener("input", () => setTime(data.t[Number(slider.value)], "slider"));
    $("play").addEventListener("click", () => setPlaying(!state.playing));
    $("speed").addEventListener("change", (e) => setSpeed(Number(e.target.value)));
    $("show-truth").addEventListener("change", (e) => { state.showTruth = e.target.checked; redraw(); });
    window.addEventListener("keydown", onKey);
    window.addEventListener("resize", redraw);
    window.addEventListener("hashchange", applyFragment);
    wireOrbit();
  }

  // Space plays or pauses, the arrows step a frame; a focused select keeps its keys, and
  // a focused button or checkbox its space.
  function onKey(e) {
    if (e.target.tagName === "SELECT") return;
    if (e.key === " " && (e.target.tagName === "BUTTON" || e.target.type === "checkbox")) return;
    const k = frameAt(state.t);
    if (e.key === " ") setPlaying(!state.playing);
    else if (e.key === "ArrowRight") setTime(data.t[Math.min(N - 1, k + 1)], "key");
    else if (e.key === "ArrowLeft") setTime(data.t[Math.max(0, k - 1)], "key");
    else return;
    e.preventDefault();
  }

  function wireOrbit() {
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
    canvas.addEventListener("pointerup", () => { drag = null; });
    canvas.addEventListener("pointermove", (e) => {
      if (drag === null) return;
      cam.az -= (e.clientX - drag[0]) * 0.4;
      cam.el = Math.max(-85, Math.min(85, cam.el + (e.clientY - drag[1]) * 0.4));
      drag = [e.clientX, e.clientY];
      redraw();
    });
    canvas.addEventListener("wheel", (e) => {
      cam.dist = Math.max(3, Math.min(25, cam.dist * Math.exp(e.deltaY * 0.001)));
      e.preventDefault();
      redraw();
    }, { passive: false });
    canvas.addEventListener("dblclick", () => { Object.assign(cam, CAMERA); redraw(); });
  }

  // The URL fragment's settings (see the top of this file).
  function applyFragment() {
    const p = new URLSearchParams(location.hash.slice(1));
    const num = (k) => (p.has(k) && isFinite(Number(p.get(k))) ? Number(p.get(k)) : null);
    document.body.classList.toggle("shot", p.has("shot"));
    state.probe = p.has("probe");
    for (const k of ["az", "el", "dist"]) if (num(k) !== null) cam[k] = num(k);
    if (num("speed") !== null) setSpeed(num("speed"));
    if (p.has("truth")) { state.showTruth = p.get("truth") !== "0" && data.truth !== null; $("show-truth").checked = state.showTruth; }
    if (num("t") !== null) setTime(num("t"), "fragment");
    setPlaying(!p.has("paused"));
    if (num("slider") !== null) {
      $("slider").value = String(num("slider"));
      $("slider").dispatchEvent(new Event("input"));
    }
    redraw();
  }

  // ---- the loop ------------------------------------------------------------------

  // Advances the time when playing and draws what changed. Called at every animation
  // frame, and by a 100 ms timer when no frame came for that long (a hidden tab, or a
  // headless browser's virtual time, where animation frames are rare).
  let lastFrame = 0;
  function tick() {
    const now = performance.now();
    if (state.playing) {
      if (state.last !== null) {
        const t = state.t + ((now - state.last) / 1000) * state.speed;
        setTime(t, "play");
        if (t >= data.t[N - 1]) setPlaying(false);
      }
      state.last = now;
    }
    if (dirty) {
      dirty = false;
      draw();
    }
  }

  function onFrame() {
    lastFrame = performance.now();
    tick();
    requestAnimationFrame(onFrame);
  }

  function startLoop() {
    requestAnimationFrame(onFrame);
    setInterval(() => { if (performance.now() - lastFrame > 100) tick(); }, 100);
  }

  function describe() {
    $("title").textContent = data.estimate + (data.truthFile === null ? "" : " · truth: " + data.truthFile);
    const hasTruth = data.truth !== null;
    for (const id of ["truth-row", "truth-toggle", "error-angle"]) $(id).hidden = !hasTruth;
    $("sd-table").hidden = data.sd === null;
    if (data.sd === null) {
      $("sd-note").textContent = `No variance columns (var_${data.block}_0…3, or ` +
        `var_dtheta_${data.block}_0…2 of an error-state filter) in the estimate: no σ shown.`;
    } else {
      for (const [i, c] of data.sdColumns.entries()) {
        const row = $("sd-body").insertRow();
        row.insertCell().textContent = ROTATION
          ? `σ δθ about body ${"xyz"[i]} (rotation error)`
          : "σ " + c.replace(/^var_/, "");
        row.insertCell().id = "sd-" + i;
      }
      $("sd-note").textContent = ROTATION
        ? `σ: the square roots of ${data.sdColumns.join(", ")} (the diagonal of P of an ` +
          "error-state filter: the rotation error δθ about the body axes, in degrees; its " +
          "q_0 has no variance). The attitude bound √(Σ var) holds, to first order, for " +
          "the RMS rotation error whatever the correlations the file does not keep."
        : `σ: the square roots of ${data.sdColumns.join(", ")} (the diagonal ` +
          "of P). The attitude bound 2√(Σ var) holds, to first order, for the RMS rotation " +
          "error whatever the correlations the file does not keep; roll/pitch/yaw σ would " +
          "need them.";
    }
    $("frames-note").textContent = N < data.rows
      ? `${N} frames of the estimate's ${data.rows} rows (evenly spread, first and last kept).`
      : `${N} frames (every row of the estimate).`;
  }

  describe();
  wireControls();
  applyFragment();
  dirty = false;
  draw();
  startLoop();

  window.viewer = { data, state, camera: cam, setTime: (t) => setTime(t, "script"), setPlaying,
    setSpeed, sample, euler, draw };
})();
