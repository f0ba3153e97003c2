// End-to-end test of `dpend serve`'s page in headless Chromium (Debian's
// /usr/bin/chromium, driven by playwright-core).
//
//   DPEND_URL=http://127.0.0.1:8765 node live.mjs       (a server must be running)
//   SHOTS=dir  also writes screenshots (wide, narrow, many pendulums) there.
//
// Checks: the page loads and streams; the canvas changes between two frames;
// changing a parameter changes the motion; dragging a bob sets a new start;
// the controller switch: with LQR on, a pendulum let go near the top is
// caught and held (the readout says so), and with it off again it falls;
// "many pendulums" runs 200; a narrow screen has no sideways scrolling; the
// page made no requests outside the server; another site (a rebound DNS name)
// gets 403 for the page and for the WebSocket.
import { chromium } from "playwright-core";
import assert from "node:assert/strict";
import { mkdirSync } from "node:fs";

const BASE = (process.env.DPEND_URL || "http://127.0.0.1:8765").replace(/\/$/, "");
const SHOTS = process.env.SHOTS;
const host = new URL(BASE).host;
const ours = (u) => u.startsWith(`http://${host}/`) || u.startsWith(`ws://${host}/`) || u.startsWith("data:") || u.startsWith("blob:");

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
let failed = false;
const step = async (name, f) => {
  const t0 = Date.now();
  try {
    await f();
    console.log(`ok   ${name} (${Date.now() - t0} ms)`);
  } catch (e) {
    failed = true;
    console.log(`FAIL ${name}: ${e.stack || e}`);
  }
};

try {
  const context = await browser.newContext({ viewport: { width: 1180, height: 900 } });
  const page = await context.newPage();
  const requests = [];
  page.on("request", (r) => requests.push(r.url()));
  page.on("websocket", (ws) => requests.push(ws.url()));
  const pageErrors = [];
  page.on("pageerror", (e) => pageErrors.push(String(e)));
  const S = (expr) => page.evaluate(expr);
  const waitFor = (expr, timeout = 10000) => page.waitForFunction(expr, null, { timeout });

  await step("the page loads and frames stream", async () => {
    await page.goto(`${BASE}/#model=point-mass&m1=1&m2=1&l1=1&l2=1&g=9.81&theta1=120&theta2=150&n=1&speed=1`);
    await waitFor("window.dpend && window.dpend.frames > 10");
    assert.equal(await page.title(), "dpend live");
    const sc = await S("window.dpend.scenario");
    assert.ok(Math.abs(sc.theta1 - (120 * Math.PI) / 180) < 1e-9, "theta1 from the URL");
  });

  await step("the canvas changes between two frames", async () => {
    const shot = () => S("document.querySelector('#view').toDataURL()");
    const a = await shot();
    await page.waitForTimeout(150);
    const b = await shot();
    assert.notEqual(a, b);
  });

  await step("changing a parameter changes the motion", async () => {
    const stateAt1 = async () => {
      await waitFor("window.dpend.frame && window.dpend.frame.t > 1.1");
      return S(`(() => { const r = window.dpend.rows.find((r) => Math.abs(r[0] - 1) < 1e-9); return r && r.slice(1, 5); })()`);
    };
    await page.click("#reset");
    await waitFor("window.dpend.frame && window.dpend.frame.t < 0.5");
    const before = await stateAt1();
    assert.ok(before, "a row at t = 1");
    await page.fill("input[name=g]", "3");
    await page.dispatchEvent("input[name=g]", "change");
    await waitFor("window.dpend.scenario.g === 3");
    assert.match(await S("location.hash"), /g=3(&|$)/);
    await page.click("#reset");
    await waitFor("window.dpend.frame && window.dpend.frame.t < 0.5");
    const after = await stateAt1();
    assert.ok(after, "a row at t = 1 after the change");
    const diff = Math.max(...before.map((v, i) => Math.abs(v - after[i])));
    assert.ok(diff > 1e-2, `motion unchanged: ${before} vs ${after}`);
  });

  await step("dragging a bob sets a new start", async () => {
    await page.click("#play"); // pause
    await waitFor("window.dpend.running === false");
    const box = await page.locator("#view").boundingBox();
    const { tip, target, th1 } = await S(`(() => {
      const d = window.dpend, b = d.frame.bobs, l2 = d.scenario.l2;
      return { tip: d.toScreen(b[2], b[3]), target: d.toScreen(b[0] + l2, b[1]), th1: d.frame.state[0] };
    })()`);
    await page.mouse.move(box.x + tip[0], box.y + tip[1]);
    await page.mouse.down();
    await page.mouse.move(box.x + (tip[0] + target[0]) / 2, box.y + (tip[1] + target[1]) / 2, { steps: 4 });
    await page.mouse.move(box.x + target[0], box.y + target[1], { steps: 4 });
    await page.mouse.up();
    await waitFor("window.dpend.running === true && Math.abs(window.dpend.scenario.theta2 - Math.PI / 2) < 0.05");
    const sc = await S("window.dpend.scenario");
    assert.ok(Math.abs(sc.theta1 - th1) < 1e-3, `theta1 kept: ${sc.theta1} vs ${th1}`);
    assert.equal(sc.omega1, 0);
    assert.equal(sc.omega2, 0);
    const shown = Number(await page.inputValue("input[name=theta2]"));
    assert.ok(Math.abs(shown - 90) < 3, `form shows ${shown}`);
    assert.match(await S("location.hash"), /theta2=(89|90)\./);
  });

  await step("the controller switch: LQR catches a pendulum let go near the top", async () => {
    await page.selectOption("select[name=mode]", "lqr");
    await waitFor("window.dpend.control && window.dpend.control.mode === 'lqr'");
    assert.match(await S("location.hash"), /mode=lqr/);
    // Start upright, held there, then drag the tip 8° off and let go.
    await page.fill("input[name=theta1]", "180");
    await page.fill("input[name=theta2]", "180");
    await page.dispatchEvent("input[name=theta2]", "change");
    // (The frames of the run before may still come in: wait for the new run's.)
    await waitFor("window.dpend.running && Math.abs(window.dpend.frame.state[0] - Math.PI) < 1e-6 && Math.abs(window.dpend.frame.state[1] - Math.PI) < 1e-6 && window.dpend.frame.t > 0.3");
    await page.click("#play"); // pause
    await waitFor("window.dpend.running === false");
    // Filling the form scrolled the page: bring the canvas back into view.
    await page.evaluate(() => window.scrollTo(0, 0));
    const box = await page.locator("#view").boundingBox();
    const { tip, target } = await S(`(() => {
      const d = window.dpend, b = d.frame.bobs, l2 = d.scenario.l2, a = Math.PI + 8 * Math.PI / 180;
      return { tip: d.toScreen(b[2], b[3]), target: d.toScreen(b[0] + l2 * Math.sin(a), b[1] - l2 * Math.cos(a)) };
    })()`);
    await page.mouse.move(box.x + tip[0], box.y + tip[1]);
    await page.mouse.down();
    await page.mouse.move(box.x + (tip[0] + target[0]) / 2, box.y + (tip[1] + target[1]) / 2, { steps: 4 });
    await page.mouse.move(box.x + target[0], box.y + target[1], { steps: 4 });
    await page.mouse.up();
    await waitFor("window.dpend.running === true && Math.cos(window.dpend.scenario.theta2 - Math.PI - 8 * Math.PI / 180) > 0.9995");
    assert.equal(await S("window.dpend.control.mode"), "lqr", "the controller stays on for the new start");
    // The torques act at once, and are shown.
    await waitFor("window.dpend.frame.t < 0.5 && window.dpend.frame.torque.some((v) => Math.abs(v) > 0.1)");
    assert.match(await page.textContent("#torque"), /τ₁ -?\d+\.\d\d, τ₂ -?\d+\.\d\d N m/);
    await waitFor("window.dpend.caught === true && window.dpend.frame.t > 1", 20000);
    assert.match(await page.textContent("#caught"), /^caught/);
    assert.ok(await S("window.dpend.frame.upright < 1 * Math.PI / 180"));
    // Off again: it falls.
    await page.selectOption("select[name=mode]", "off");
    await waitFor("window.dpend.control.mode === 'off'");
    await waitFor("window.dpend.frame.upright > 1", 30000);
    assert.equal(await page.textContent("#caught"), "controller off");
    assert.deepEqual(await S("window.dpend.frame.torque"), [0, 0]);
  });

  await step("a refused controller says why and changes nothing", async () => {
    await page.fill("input[name=limit]", "0"); // the page allows 0, the server wants > 0
    await page.dispatchEvent("input[name=limit]", "change");
    await waitFor("window.dpend.errors.some((e) => e.field === 'limit')");
    assert.match(await page.textContent("#status"), /limit must be a finite number in \(0, 1000\]/);
    assert.equal(await S("window.dpend.control.limit"), null);
    assert.equal(await page.inputValue("input[name=limit]"), "");
  });

  await step("many pendulums: 200 at 1e-6", async () => {
    await page.fill("input[name=theta1]", "150");
    await page.fill("input[name=theta2]", "170");
    await page.click("#many");
    await waitFor("window.dpend.frame && window.dpend.frame.energy.length === 200 && window.dpend.frame.t > 2");
    if (SHOTS) {
      await page.evaluate(() => window.dpend.frame.t); // settle
      await waitFor("window.dpend.frame.t > 12", 30000).catch(() => {});
      mkdirSync(SHOTS, { recursive: true });
      await page.evaluate(() => window.scrollTo(0, 0));
      await page.screenshot({ path: `${SHOTS}/live-many.png` });
    }
  });

  await step("a link reproduces the scenario", async () => {
    const url = await S("location.href");
    const p2 = await context.newPage();
    p2.on("request", (r) => requests.push(r.url()));
    p2.on("websocket", (ws) => requests.push(ws.url()));
    await p2.goto(url);
    await p2.waitForFunction("window.dpend && window.dpend.scenario && window.dpend.frames > 2");
    const a = await S("window.dpend.scenario"), b = await p2.evaluate("window.dpend.scenario");
    for (const k of ["model", "m1", "m2", "l1", "l2", "g", "n", "spread", "speed"]) assert.equal(b[k], a[k], k);
    assert.ok(Math.abs(a.theta2 - b.theta2) < 1e-6);
    await p2.close();
  });

  await step("the CSV download", async () => {
    const [dl] = await Promise.all([page.waitForEvent("download"), page.click("#csv")]);
    assert.equal(dl.suggestedFilename(), "dpend-trajectory.csv");
  });

  await step("readable on a narrow screen", async () => {
    const narrow = await browser.newContext({ viewport: { width: 375, height: 800 }, deviceScaleFactor: 2 });
    const p = await narrow.newPage();
    p.on("request", (r) => requests.push(r.url()));
    p.on("websocket", (ws) => requests.push(ws.url()));
    await p.goto(`${BASE}/#theta1=120&theta2=150`);
    await p.waitForFunction("window.dpend && window.dpend.frames > 30");
    const overflow = await p.evaluate("document.documentElement.scrollWidth - window.innerWidth");
    assert.ok(overflow <= 1, `scrolls sideways by ${overflow}px`);
    const w = await p.evaluate("document.querySelector('#view').getBoundingClientRect().width");
    assert.ok(w > 300, `canvas ${w}px wide`);
    if (SHOTS) await p.screenshot({ path: `${SHOTS}/live-narrow.png`, fullPage: true });
    await narrow.close();
  });

  if (SHOTS) {
    await page.fill("input[name=theta1]", "120");
    await page.fill("input[name=theta2]", "150");
    await page.fill("input[name=n]", "1");
    await page.click("#reset");
    await page.waitForFunction("window.dpend.frame && window.dpend.frame.energy.length === 1 && window.dpend.frame.t > 20", null, { timeout: 40000 }).catch(() => {});
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.screenshot({ path: `${SHOTS}/live.png` });
  }

  await step("no external requests, no page errors", async () => {
    const outside = requests.filter((u) => !ours(u));
    assert.deepEqual(outside, []);
    assert.ok(requests.length >= 4, `${requests.length} requests`);
    assert.deepEqual(pageErrors, []);
  });
  await step("other sites cannot drive the server (Host and Origin checks)", async () => {
    // DNS rebinding: evil.example resolves to the server's address; the
    // server refuses the name. A WebSocket from that page is refused too.
    const base = new URL(BASE);
    const rebound = await chromium.launch({
      executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
      headless: true,
      args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        `--host-resolver-rules=MAP evil.example ${base.hostname}`],
    });
    try {
      const p = await rebound.newPage();
      const socketErrors = [];
      p.on("websocket", (ws) => ws.on("socketerror", (e) => socketErrors.push(String(e))));
      const r = await p.goto(`http://evil.example:${base.port}/`);
      assert.equal(r.status(), 403);
      assert.match(await p.textContent("body"), /--allow-host evil\.example/);
      const got = await p.evaluate((url) => new Promise((done) => {
        const ws = new WebSocket(url);
        ws.onopen = () => done("open");
        ws.onclose = (e) => done(`closed ${e.code}`);
      }), `ws://${base.host}/ws`);
      assert.equal(got, "closed 1006");
      assert.ok(socketErrors.some((e) => e.includes("403")), socketErrors.join("; "));
    } finally {
      await rebound.close();
    }
  });
} finally {
  await browser.close();
}
if (failed) {
  console.log("e2e: FAILED");
  process.exit(1);
}
console.log("e2e: all passed");
