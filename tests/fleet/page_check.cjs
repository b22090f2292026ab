// The depot page in a real headless browser (Debian's chromium driven by
// playwright-core from .cache/node, installed by tests/fleet/setup.sh).
// Usage: node page_check.cjs URL WANT VEHICLE... [SCREENSHOT.png]
//   WANT "rows": every VEHICLE has a row with a status and plots of at
//   least 3 points; "gone=V": that, and V's row says GONE.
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
    await page.goto(url);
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
