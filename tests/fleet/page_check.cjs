// The depot page in a real headless browser (Debian's chromium driven by
// playwright-core from .cache/node, installed by tests/fleet/setup.sh).
// Usage: node page_check.cjs URL WANT VEHICLE... [SCREENSHOT.png]
//   WANT "rows": every VEHICLE has a row with a status and plots of at
//   least 3 points; "gone=V": that, and V's row says GONE; "count=N": N
//   rows at least (no VEHICLE given), then 2 N more events (30 s at
//   most) watched: prints
//   when the N rows were on screen by the page's clock and when this
//   script saw them (ms after the navigation started), when the event
//   stream had delivered the first and the N-th event, and
//   the page's own counts (window.fleetPage: events, flushes, rows and
//   plots drawn, the longest flush) and the main thread's longest task.
// Prints what the page shows (and the page's script errors) as one JSON
// line; exits 1 after 30 s without.
"use strict";
const path = require("path");
const fs = require("fs");
const os = require("os");
const { chromium } = require(process.env.PLAYWRIGHT_CORE ||
  path.join(__dirname, "../../.cache/node/node_modules/playwright-core"));

const [url, want, ...rest] = process.argv.slice(2);
const shot = rest.length && rest[rest.length - 1].endsWith(".png") ? rest.pop() : null;
const vehicles = rest;

(async () => {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), "hvac-chromium-"));
  const ctx = await chromium.launchPersistentContext(profile, {
    executablePath: "/usr/bin/chromium",
    headless: true,
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--no-first-run"],
  });
  try {
    const page = ctx.pages()[0] || await ctx.newPage();
    // Script errors on the page (a row keyed badly throws on every event).
    const errors = [];
    page.on("pageerror", e => errors.push(String(e)));
    if (want.startsWith("count=")) {
      // When the page's event stream delivered its events (ms after the
      // navigation started): the server's side of the time to the rows.
      await page.addInitScript(() => {
        window.eventTimes = [];
        const ES = window.EventSource;
        window.EventSource = function (u) {
          const es = new ES(u);
          es.addEventListener("message", () => window.eventTimes.push(performance.now()));
          return es;
        };
      });
    }
    await page.goto(url);
    if (want.startsWith("count=")) {
      const n = Number(want.slice(6));
      // Long tasks (> 50 ms) of the main thread, as Chromium reports them.
      await page.evaluate(() => {
        window.longTasks = [];
        new PerformanceObserver(l => { for (const e of l.getEntries()) window.longTasks.push(e.duration); })
          .observe({ type: "longtask", buffered: true });
      });
      const t0 = Date.now();
      let have = 0;
      while ((have = await page.evaluate(() => document.querySelectorAll("#rows tr").length)) < n) {
        if (Date.now() - t0 > 30000) {
          console.log(JSON.stringify({ rows: have, errors: errors.slice(0, 5), error_count: errors.length }));
          process.exitCode = 1;
          return;
        }
        await page.waitForTimeout(50);
      }
      const at = await page.evaluate((n) => ({ nav: performance.timeOrigin, now: performance.now(), stats: { ...window.fleetPage },
        first_event_ms: window.eventTimes[0], nth_event_ms: window.eventTimes[n - 1], events_heard: window.eventTimes.length }), n);
      const before = at.stats;
      // Then 2 N events more (or 30 s), the page's counts over them.
      const w0 = Date.now();
      while (Date.now() - w0 < 30000
        && (await page.evaluate(() => window.fleetPage.events)) - before.events < 2 * n) {
        await page.waitForTimeout(250);
      }
      const window_ms = await page.evaluate((t) => performance.now() - t, at.now);
      const after = await page.evaluate(() => ({ stats: { ...window.fleetPage }, longest_task_ms: Math.max(0, ...window.longTasks),
        long_tasks: window.longTasks.length, rows: document.querySelectorAll("#rows tr").length,
        ages: [...document.querySelectorAll("#rows td.age")].filter(td => td.textContent !== "–").length }));
      // The page's own clock: when the N-th row was first on screen.
      const painted = (before.rows_painted || []).find(([, k]) => k >= n);
      console.log(JSON.stringify({ rows_painted_ms: painted ? painted[0] : null, rows_seen_ms: at.now, first_rows_ms: before.first_rows_ms, first_event_ms: at.first_event_ms,
        nth_event_ms: at.nth_event_ms, events_heard: at.events_heard, before, after: after.stats,
        window_ms, longest_task_ms: after.longest_task_ms, long_tasks: after.long_tasks, rows: after.rows, ages: after.ages,
        errors: errors.slice(0, 5), error_count: errors.length }));
      if (shot) await page.screenshot({ path: shot });
      return;
    }
    const read = () => page.evaluate((vs) => {
      // Entries, not an object: a vehicle named "__proto__" assigned as
      // out[v] would set the prototype instead.
      const out = [];
      for (const v of vs) {
        const tr = document.getElementById("bus-" + v);
        if (!tr) continue;
        const cell = c => tr.querySelector("td." + c).textContent;
        const pts = s => (tr.querySelector(`polyline[data-series="${s}"]`).getAttribute("points") || "")
          .trim().split(/\s+/).filter(Boolean).length;
        out.push([v, { status: cell("status"), mode: cell("mode"), heat: cell("heat"), cool: cell("cool"),
          cab: cell("cab"), power: cell("p"), baseline: cell("base"), age: cell("age"), link: cell("link"),
          heat_points: pts("heat"), cab_points: pts("cab"), power_points: pts("power") }]);
      }
      return { state: document.getElementById("state").textContent, buses: out };
    }, vehicles).then(s => ({ state: s.state, buses: new Map(s.buses) }));
    // Printed by hand: an object would turn a "__proto__" key into its
    // prototype.
    const json = (s) => `{"state":${JSON.stringify(s.state)},"errors":${JSON.stringify(errors.slice(0, 5))},`
      + `"error_count":${errors.length},"buses":{`
      + [...s.buses].map(([v, r]) => `${JSON.stringify(v)}:${JSON.stringify(r)}`).join(",") + "}}";
    // Every bus with a status and plots of 3 points at least (on a page
    // opened late they come from /history.json), and for "gone=V" V GONE.
    const plotted = (s) => vehicles.every(v => s.buses.has(v) && s.buses.get(v).status !== "–"
      && s.buses.get(v).heat_points >= 3 && s.buses.get(v).cab_points >= 3 && s.buses.get(v).power_points >= 3);
    const done = (s) => plotted(s) && (want === "rows"
      || (want.startsWith("gone=") && s.buses.has(want.slice(5)) && s.buses.get(want.slice(5)).link === "GONE"));
    const t0 = Date.now();
    let s = await read();
    while (!done(s)) {
      if (Date.now() - t0 > 30000) {
        console.log(json(s));
        process.exitCode = 1;
        return;
      }
      await page.waitForTimeout(200);
      s = await read();
    }
    if (shot) await page.screenshot({ path: shot, fullPage: true });
    console.log(json(s));
  } finally {
    await ctx.close();
    fs.rmSync(profile, { recursive: true, force: true });
  }
})().catch(e => { console.error(e); process.exit(2); });
