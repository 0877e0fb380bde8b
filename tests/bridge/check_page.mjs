// quad-bridge's built-in page in a real browser (Debian's Chromium, headless,
// driven by playwright-core; tests/bridge/bridge_test.sh):
//   node check_page.mjs http://127.0.0.1:PORT/ SCREENSHOT.png
// The plots update with sim time, the health table fills, a gain is set and
// the attitude law swapped with the page's own controls.
import { chromium } from "playwright-core";

const [url, shot] = process.argv.slice(2);
const fail = (msg) => { console.error("FAIL: " + msg); process.exit(1); };
const ok = (msg) => console.log("ok   " + msg);
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium", args: ["--no-sandbox", "--no-proxy-server"] });
try {
  const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  await page.goto(url);
  const simTime = async () => Number(await page.textContent("#sim-time"));
  await page.waitForFunction(() => Number(document.querySelector("#sim-time").textContent) > 0, null, { timeout: 10000 });
  const t0 = await simTime();
  await page.waitForTimeout(1500);
  const t1 = await simTime();
  if (!(t1 > t0 + 0.5)) fail(`sim time on the page went ${t0} -> ${t1}`);
  // The position plot has drawn lines: non-background pixels in its canvas.
  const inked = await page.evaluate(() => {
    const c = document.querySelector("#plot-z");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0) n++;
    return n;
  });
  if (inked < 500) fail(`the z plot has ${inked} drawn pixels`);
  const rows = await page.locator("#health tr").count();
  if (rows < 5) fail(`the health table has ${rows} rows`);
  ok(`page live: sim time ${t0.toFixed(2)} -> ${t1.toFixed(2)} s in 1.5 s, z plot drawn (${inked} pixels), health of ${rows} components`);
  await page.screenshot({ path: shot });
  ok("screenshot " + shot);
  // A gain with the page's control.
  await page.waitForFunction(() => document.querySelectorAll("#gain-name option").length >= 12, null, { timeout: 5000 });
  await page.selectOption("#gain-name", "gains.position.tau1");
  await page.fill("#gain-value", "45");
  await page.click("#gain-set");
  await page.waitForFunction(() => document.querySelector("#log").textContent.includes("gains.position.tau1 is now 45"), null, { timeout: 5000 });
  ok("gain set from the page: gains.position.tau1 is now 45 (confirmed by the controller)");
  // The attitude law with the page's control.
  await page.selectOption("#swap-loop", "attitude");
  await page.selectOption("#swap-law", "ntsmc");
  await page.click("#swap");
  await page.waitForFunction(() => document.querySelector("#law-attitude").textContent.startsWith("ntsmc"), null, { timeout: 5000 });
  ok(`law swapped from the page: attitude law shows "${await page.textContent("#law-attitude")}"`);
  await page.selectOption("#swap-law", "stntsmc");
  await page.click("#swap");
  await page.waitForFunction(() => document.querySelector("#law-attitude").textContent.startsWith("stntsmc"), null, { timeout: 5000 });
  if (errors.length) fail("page errors: " + errors.join("; "));
  ok("and back to stntsmc; no script error on the page");
} finally {
  await browser.close();
}
