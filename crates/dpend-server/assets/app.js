// dpend live: draws what the server computes. Protocol: docs/protocol.md.
"use strict";
(() => {
  const DEG = Math.PI / 180;
  const $ = (s) => document.querySelector(s);
  const form = $("#controls");
  const view = $("#view"), vctx = view.getContext("2d");
  const ecan = $("#energy"), ectx = ecan.getContext("2d");
  const pcan = $("#poincare"), pctx = pcan.getContext("2d");
  const statusEl = $("#status"), playBtn = $("#play"), speedSel = $("#speed"), clock = $("#clock");

  // Fields of the scenario and where they live; angles are degrees on the page, radians on the wire.
  const PHYSICS = ["model", "m1", "m2", "l1", "l2", "g", "b1", "b2"];
  const START = ["theta1", "theta2", "omega1", "omega2", "n", "spread"];
  // The controller's fields (a `control` message; they persist across starts).
  const CONTROL = ["mode", "input", "limit"];
  // Caught: this close to upright (rad) and this slow (rad/s).
  const CAUGHT_ANGLE = 1 * DEG, CAUGHT_SPEED = 0.1;
  const MAX_ROWS = 200000, MAX_POINTS = 40000, MAX_ENERGY = 4000;

  // State the end-to-end test reads (window.dpend).
  const S = {
    ws: null, running: true, scenario: null, frame: null, frames: 0,
    trails: [], rows: [], energy: [], points: [], errors: [],
    drag: null, preview: null, toScreen: null, control: null,
  };
  window.dpend = S;

  // ---- the scenario <-> the form <-> the URL ----
  function readForm() {
    const f = form.elements, s = {};
    s.model = f.model.value;
    for (const k of ["m1", "m2", "l1", "l2", "g", "b1", "b2", "omega1", "omega2", "spread"]) s[k] = Number(f[k].value);
    s.theta1 = Number(f.theta1.value) * DEG;
    s.theta2 = Number(f.theta2.value) * DEG;
    s.n = Math.round(Number(f.n.value));
    s.speed = Number(speedSel.value);
    return s;
  }
  const round = (x, d) => Number(x.toFixed(d));
  function writeForm(s) {
    const f = form.elements;
    if (s.model === "point-mass" || s.model === "rods" || s.model === "rig") f.model.value = s.model;
    for (const k of ["m1", "m2", "l1", "l2", "g", "b1", "b2", "omega1", "omega2", "spread", "n"]) if (k in s) f[k].value = s[k];
    if ("theta1" in s) f.theta1.value = round(s.theta1 / DEG, 4);
    if ("theta2" in s) f.theta2.value = round(s.theta2 / DEG, 4);
    if ("speed" in s) {
      const v = String(s.speed);
      if (![...speedSel.options].some((o) => o.value === v)) speedSel.add(new Option(v + "×", v));
      speedSel.value = v;
    }
  }
  // The controller's settings: the form <-> a `control` message / the state's `control`.
  function readControl() {
    const f = form.elements, v = f.limit.value.trim();
    return { mode: f.mode.value, input: f.input.value, limit: v === "" ? null : Number(v) };
  }
  function writeControl(c) {
    const f = form.elements;
    if (c.mode) f.mode.value = c.mode;
    if (c.input) f.input.value = c.input;
    if ("limit" in c) f.limit.value = c.limit == null ? "" : c.limit;
  }
  function fromUrl() {
    const q = new URLSearchParams(location.hash.slice(1) || location.search.slice(1));
    const s = {};
    for (const [k, v] of q) {
      if (k === "model") s.model = v;
      else if (k === "mode" || k === "input") s[k] = v;
      else if (k === "limit") s.limit = v === "" ? null : Number(v);
      else if (k === "theta1" || k === "theta2") s[k] = Number(v) * DEG; // degrees in the URL
      else if ([...PHYSICS, ...START, "speed"].includes(k)) s[k] = Number(v);
    }
    return s;
  }
  function toUrl(s) {
    const q = new URLSearchParams();
    q.set("model", s.model);
    for (const k of ["m1", "m2", "l1", "l2", "g", "b1", "b2"]) q.set(k, s[k]);
    q.set("theta1", round(s.theta1 / DEG, 6));
    q.set("theta2", round(s.theta2 / DEG, 6));
    for (const k of ["omega1", "omega2", "n", "spread", "speed"]) q.set(k, s[k]);
    const c = readControl();
    if (c.mode !== "off" || c.input !== "both" || c.limit != null) {
      q.set("mode", c.mode); q.set("input", c.input);
      if (c.limit != null) q.set("limit", c.limit);
    }
    history.replaceState(null, "", "#" + q.toString());
  }

  // ---- the connection ----
  function send(msg) {
    if (S.ws && S.ws.readyState === WebSocket.OPEN) S.ws.send(JSON.stringify(msg));
  }
  function status(text, bad) {
    statusEl.textContent = text;
    statusEl.classList.toggle("error", !!bad);
  }
  function start() {
    const s = readForm();
    toUrl(s);
    S.trails = []; S.rows = []; S.energy = []; S.points = [];
    send({ type: "start", ...s });
  }
  function connect() {
    const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws");
    S.ws = ws;
    ws.onopen = () => {
      status("connected");
      start();
      // A controller named in the URL; otherwise the server's (dpend serve --controller).
      if (fromUrl().mode) send({ type: "control", ...readControl() });
    };
    ws.onclose = (ev) => {
      const why = ev.reason ? ` (${ev.code}: ${ev.reason})` : "";
      status(`disconnected${why}: reload the page to reconnect`, true);
    };
    ws.onmessage = (ev) => {
      let m;
      try { m = JSON.parse(ev.data); } catch { return; }
      if (m.type === "frame") onFrame(m);
      else if (m.type === "state") {
        S.scenario = m.scenario;
        // The rig's masses, lengths and g are the server's: show them.
        if (m.scenario.model === "rig") writeForm({ m1: m.scenario.m1, m2: m.scenario.m2, l1: m.scenario.l1, l2: m.scenario.l2, g: m.scenario.g });
        S.running = m.running;
        playBtn.textContent = m.running ? "Pause" : "Play";
        S.control = m.control;
        writeControl(m.control);
        for (const k of CONTROL) form.elements[k].classList.remove("bad");
        if (m.control.off_because) status("controller off: " + m.control.off_because, true);
        else status(m.running ? "running" : "paused");
      } else if (m.type === "error") {
        S.errors.push(m);
        status("server: " + m.message, true);
        if (m.field && form.elements[m.field]) form.elements[m.field].classList.add("bad");
        // A refused `control` message changed nothing: show the controller as it is.
        if (m.field && CONTROL.includes(m.field) && S.control) writeControl(S.control);
      }
    };
  }

  function onFrame(f) {
    S.frame = f; S.frames++;
    const n = f.energy.length;
    if (f.frame === 0) { S.trails = []; S.rows = []; S.energy = []; }
    const keep = n > 20 ? 40 : 400;
    for (let i = 0; i < n; i++) {
      const tr = S.trails[i] || (S.trails[i] = []);
      tr.push(f.bobs[4 * i + 2], f.bobs[4 * i + 3]);
      if (tr.length > 2 * keep) tr.splice(0, tr.length - 2 * keep);
    }
    if (S.rows.length < MAX_ROWS) S.rows.push([f.t, ...f.state, ...f.bobs.slice(0, 4), f.energy[0], ...f.torque]);
    S.energy.push([f.t, f.energy[0]]);
    if (S.energy.length > MAX_ENERGY) S.energy = S.energy.filter((_, i) => i % 2 === 0);
    for (const p of f.poincare) S.points.push(p);
    if (S.points.length > MAX_POINTS) S.points.splice(0, S.points.length - MAX_POINTS);
    clock.textContent = "t = " + f.t.toFixed(2) + " s";
    showControl(f);
  }
  // The torques, the distance to upright and whether it is caught.
  function showControl(f) {
    const on = S.control && S.control.mode !== "off";
    $("#torque").textContent = `τ₁ ${f.torque[0].toFixed(2)}, τ₂ ${f.torque[1].toFixed(2)} N m`;
    $("#upright").textContent = `${(f.upright / DEG).toFixed(2)}° from upright`;
    const still = Math.max(Math.abs(f.state[2]), Math.abs(f.state[3])) < CAUGHT_SPEED;
    const caught = f.upright < CAUGHT_ANGLE && still;
    const el = $("#caught");
    el.className = !on ? "off" : caught ? "yes" : "no";
    el.textContent = !on ? "controller off" : caught ? "caught: held upright" : f.law === "swing-up" ? "swinging up" : "not caught";
    S.caught = on && caught;
  }

  // ---- drawing ----
  function fitCanvas(c) {
    const r = c.getBoundingClientRect(), d = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(r.width * d)), h = Math.max(1, Math.round(r.height * d));
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  }
  function geometry() {
    const s = S.scenario || readForm();
    const w = view.width, h = view.height;
    const k = (Math.min(w, h) / 2) * 0.92 / (s.l1 + s.l2);
    const cx = w / 2, cy = h / 2;
    S.toScreen = (x, y) => [(cx + k * x) / (window.devicePixelRatio || 1), (cy - k * y) / (window.devicePixelRatio || 1)];
    return { k, cx, cy, s };
  }
  const hue = (i, n) => (n <= 1 ? 210 : (360 * i) / n);
  function drawView() {
    fitCanvas(view);
    const { k, cx, cy, s } = geometry();
    const X = (x) => cx + k * x, Y = (y) => cy - k * y;
    const ctx = vctx, d = window.devicePixelRatio || 1;
    ctx.clearRect(0, 0, view.width, view.height);
    let bobs = S.frame ? S.frame.bobs : [];
    if (S.preview) bobs = S.preview;
    const n = bobs.length / 4;
    // fading trails of the tips, drawn in 8 bands of rising opacity
    if (!S.preview) {
      ctx.lineWidth = 1.5 * d;
      for (let i = 0; i < n; i++) {
        const tr = S.trails[i];
        if (!tr || tr.length < 4) continue;
        const m = tr.length / 2, bands = 8;
        for (let b = 0; b < bands; b++) {
          const a = Math.floor((b * (m - 1)) / bands), z = Math.floor(((b + 1) * (m - 1)) / bands);
          if (z <= a) continue;
          ctx.strokeStyle = `hsla(${hue(i, n)}, 70%, 45%, ${((b + 1) / bands) * (n > 20 ? 0.35 : 0.8)})`;
          ctx.beginPath();
          ctx.moveTo(X(tr[2 * a]), Y(tr[2 * a + 1]));
          for (let j = a + 1; j <= z; j++) ctx.lineTo(X(tr[2 * j]), Y(tr[2 * j + 1]));
          ctx.stroke();
        }
      }
    }
    // rods and bobs
    const rodW = (s.model === "rods" ? 5 : 2) * d * (n > 20 ? 0.5 : 1);
    const r1 = (n > 20 ? 3 : 4 + 4 * Math.cbrt(s.m1)) * d, r2 = (n > 20 ? 3 : 4 + 4 * Math.cbrt(s.m2)) * d;
    for (let i = n - 1; i >= 0; i--) {
      const [x1, y1, x2, y2] = bobs.slice(4 * i, 4 * i + 4);
      const col = `hsla(${hue(i, n)}, 65%, 40%, ${n > 20 ? 0.6 : 1})`;
      ctx.strokeStyle = n > 20 ? col : "#333";
      ctx.lineWidth = rodW;
      ctx.beginPath(); ctx.moveTo(cx, cy); ctx.lineTo(X(x1), Y(y1)); ctx.lineTo(X(x2), Y(y2)); ctx.stroke();
      if (s.model !== "rods" || n > 20) {
        ctx.fillStyle = col;
        ctx.beginPath(); ctx.arc(X(x1), Y(y1), r1, 0, 2 * Math.PI); ctx.fill();
        ctx.beginPath(); ctx.arc(X(x2), Y(y2), r2, 0, 2 * Math.PI); ctx.fill();
      }
    }
    ctx.fillStyle = "#111";
    ctx.beginPath(); ctx.arc(cx, cy, 3 * d, 0, 2 * Math.PI); ctx.fill();
    // The controller's readout, where the user drags.
    if (S.control && S.control.mode !== "off" && S.frame && !S.preview) {
      const f = S.frame;
      ctx.font = `${12 * d}px sans-serif`;
      ctx.fillStyle = S.caught ? "#1e7b34" : "#b3261e";
      const lim = S.control.limit == null ? "" : `, limit ${S.control.limit} N m`;
      const law = f.law === "swing-up" ? "swing-up" : "LQR";
      ctx.fillText(`${law} (${S.control.input}${lim}): τ = (${f.torque[0].toFixed(2)}, ${f.torque[1].toFixed(2)}) N m`, 8 * d, 18 * d);
      ctx.fillText(`${(f.upright / DEG).toFixed(2)}° from upright${S.caught ? ": caught" : ""}`, 8 * d, 34 * d);
    }
  }
  function axes(ctx, c, xs, ys, xl, yl) {
    const d = window.devicePixelRatio || 1;
    ctx.fillStyle = "#6b6b70"; ctx.font = `${10 * d}px sans-serif`;
    ctx.fillText(yl, 4 * d, 12 * d);
    ctx.fillText(xl, c.width - ctx.measureText(xl).width - 4 * d, c.height - 4 * d);
    ctx.fillText(xs, 4 * d, c.height - 4 * d);
    ctx.fillText(ys, 4 * d, 24 * d);
  }
  function drawEnergy() {
    fitCanvas(ecan);
    const ctx = ectx, c = ecan, d = window.devicePixelRatio || 1;
    ctx.clearRect(0, 0, c.width, c.height);
    const e = S.energy;
    if (e.length < 2) return;
    let lo = Infinity, hi = -Infinity;
    for (const [, v] of e) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    // At least ±0.1 % of |E| (or 1 mJ): conserved energy draws as a flat line, not as round-off magnified.
    const mid = (lo + hi) / 2, half = Math.max((hi - lo) / 2, 1e-3 * Math.max(1, Math.abs(mid)));
    lo = mid - 1.1 * half; hi = mid + 1.1 * half;
    const t0 = e[0][0], t1 = Math.max(e[e.length - 1][0], t0 + 1e-9);
    const pad = 28 * d;
    const X = (t) => pad + ((c.width - pad - 6 * d) * (t - t0)) / (t1 - t0);
    const Y = (v) => c.height - pad / 1.5 - ((c.height - pad) * (v - lo)) / (hi - lo);
    ctx.strokeStyle = "#1f5fbf"; ctx.lineWidth = 1.5 * d;
    ctx.beginPath();
    e.forEach(([t, v], i) => (i ? ctx.lineTo(X(t), Y(v)) : ctx.moveTo(X(t), Y(v))));
    ctx.stroke();
    axes(ctx, c, `t ${t0.toFixed(1)}–${t1.toFixed(1)} s`, `${lo.toPrecision(6)} … ${hi.toPrecision(6)} J`, "t", "E (J)");
    const e0 = e[0][1], drift = (e[e.length - 1][1] - e0) / Math.max(Math.abs(e0), 1e-300);
    $("#drift").textContent = `(relative change ${drift.toExponential(1)})`;
  }
  function drawPoincare() {
    fitCanvas(pcan);
    const ctx = pctx, c = pcan, d = window.devicePixelRatio || 1;
    ctx.clearRect(0, 0, c.width, c.height);
    const pts = S.points;
    let wmax = 1;
    for (const p of pts) wmax = Math.max(wmax, Math.abs(p[2]));
    const pad = 16 * d;
    const X = (a) => pad + ((c.width - 2 * pad) * (a + Math.PI)) / (2 * Math.PI);
    const Y = (w) => c.height / 2 - ((c.height / 2 - pad) * w) / wmax;
    ctx.strokeStyle = "#e4e4de"; ctx.lineWidth = d;
    ctx.beginPath(); ctx.moveTo(X(0), pad); ctx.lineTo(X(0), c.height - pad); ctx.moveTo(pad, Y(0)); ctx.lineTo(c.width - pad, Y(0)); ctx.stroke();
    const n = S.frame ? S.frame.energy.length : 1, r = Math.max(1, 1.2 * d);
    for (const [i, a, w] of pts) {
      ctx.fillStyle = `hsl(${hue(i, n)}, 70%, 40%)`;
      ctx.fillRect(X(a) - r, Y(w) - r, 2 * r, 2 * r);
    }
    axes(ctx, c, "θ₁ from −π to π", `ω₁ ±${wmax.toFixed(1)} rad/s`, `${pts.length} points`, "ω₁");
  }
  function loop() {
    drawView(); drawEnergy(); drawPoincare();
    requestAnimationFrame(loop);
  }

  // ---- dragging a bob sets the start ----
  function pointer(ev) {
    const r = view.getBoundingClientRect(), d = view.width / r.width;
    return [(ev.clientX - r.left) * d, (ev.clientY - r.top) * d];
  }
  view.addEventListener("pointerdown", (ev) => {
    if (!S.frame) return;
    const { k, cx, cy } = geometry();
    const [px, py] = pointer(ev);
    const b = S.frame.bobs;
    const dist = (x, y) => Math.hypot(cx + k * x - px, cy - k * y - py);
    const d1 = dist(b[0], b[1]), d2 = dist(b[2], b[3]);
    const grab = (30 * view.width) / view.getBoundingClientRect().width;
    if (Math.min(d1, d2) > grab) return;
    const s = readForm();
    const st = S.frame.state;
    S.drag = { which: d2 <= d1 ? 2 : 1, theta1: st[0], theta2: st[1], s };
    view.classList.add("dragging");
    view.setPointerCapture(ev.pointerId);
    send({ type: "pause" });
    ev.preventDefault();
  });
  view.addEventListener("pointermove", (ev) => {
    if (!S.drag) return;
    const { k, cx, cy } = geometry();
    const [px, py] = pointer(ev);
    const x = (px - cx) / k, y = (cy - py) / k, D = S.drag, s = D.s;
    if (D.which === 1) D.theta1 = Math.atan2(x, -y);
    else {
      const ex = s.l1 * Math.sin(D.theta1), ey = -s.l1 * Math.cos(D.theta1);
      D.theta2 = Math.atan2(x - ex, -(y - ey));
    }
    const x1 = s.l1 * Math.sin(D.theta1), y1 = -s.l1 * Math.cos(D.theta1);
    S.preview = [x1, y1, x1 + s.l2 * Math.sin(D.theta2), y1 - s.l2 * Math.cos(D.theta2)];
  });
  function endDrag() {
    if (!S.drag) return;
    const D = S.drag;
    S.drag = null;
    view.classList.remove("dragging");
    if (S.preview) {
      writeForm({ theta1: D.theta1, theta2: D.theta2, omega1: 0, omega2: 0 });
      S.preview = null;
      start();
    } else send({ type: "resume" });
  }
  view.addEventListener("pointerup", endDrag);
  view.addEventListener("pointercancel", endDrag);

  // ---- controls ----
  form.addEventListener("change", (ev) => {
    const name = ev.target.name;
    if (!name) return;
    ev.target.classList.remove("bad");
    if (!ev.target.checkValidity || ev.target.checkValidity()) {
      const s = readForm();
      if (CONTROL.includes(name)) {
        toUrl(s);
        send({ type: "control", ...readControl() });
      } else if (PHYSICS.includes(name)) {
        toUrl(s);
        const msg = { type: "set" };
        for (const k of PHYSICS) msg[k] = s[k];
        send(msg);
      } else start();
    }
  });
  form.addEventListener("submit", (ev) => ev.preventDefault());
  playBtn.addEventListener("click", () => send({ type: S.running ? "pause" : "resume" }));
  $("#reset").addEventListener("click", () => start());
  speedSel.addEventListener("change", () => {
    toUrl(readForm());
    send({ type: "set", speed: Number(speedSel.value) });
  });
  $("#many").addEventListener("click", () => {
    form.elements.n.value = 200;
    form.elements.spread.value = "1e-6";
    start();
  });
  document.addEventListener("keydown", (ev) => {
    if (ev.code === "Space" && ev.target === document.body) {
      ev.preventDefault();
      playBtn.click();
    }
  });
  $("#csv").addEventListener("click", () => {
    const head = "t,theta1,theta2,omega1,omega2,x1,y1,x2,y2,energy,tau1,tau2\n";
    const body = S.rows.map((r) => r.join(",")).join("\n");
    const a = document.createElement("a");
    a.href = URL.createObjectURL(new Blob([head + body + "\n"], { type: "text/csv" }));
    a.download = "dpend-trajectory.csv";
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  });
  $("#link").addEventListener("click", async () => {
    toUrl(readForm());
    try { await navigator.clipboard.writeText(location.href); status("link copied"); }
    catch { status("link: " + location.href); }
  });

  writeForm(fromUrl());
  writeControl(fromUrl());
  connect();
  requestAnimationFrame(loop);
})();
