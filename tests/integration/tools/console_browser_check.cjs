// kitt-console in a real browser (Debian's chromium, headless, WebGL through SwiftShader),
// driven by puppeteer-core: the page loads with no console errors, gets a WebGL context, and
// its 3-D model shows the joint angles of the LWR_STATUS with the given utime and, when CONTACT
// is given ({"link", "force", "point"} of a TTC_STATUS, world frame; "worldText": what the
// obstacle panel must show of a SIM_WORLD; "part": {"position", "held", "placed"} of the
// SIM_WORLD's part), the contact link highlighted, the f_e arrow at the contact point along the
// force, the obstacle's nearest link, and the part where it is and the last one put down.
// Usage: node console_browser_check.cjs URL UTIME JOINTS_JSON CONTACT_JSON|null TIMEOUT_MS [SCREENSHOT.png]
// Exit 0 when all holds; 1 with the reason (and what the page had) otherwise.
const { fail, withPage } = require('./console_browser_lib.cjs');

const [url, utimeArg, jointsArg, contactArg, timeoutArg, screenshot] = process.argv.slice(2);
const utime = Number(utimeArg);
const joints = JSON.parse(jointsArg);
const contact = JSON.parse(contactArg);
const timeout = Number(timeoutArg);  // ms for the state (the page's load has its own)
const kTolerance = 1e-9;  // rad: the angles are copied, not computed

withPage(url, async (page, errors) => {
  const webgl = await page.evaluate(() => !!document.createElement('canvas').getContext('webgl2'));
  if (!webgl) { fail('no WebGL 2 context (SwiftShader flags?)'); return; }
  let shown = true;
  try {
    await page.waitForFunction((u, q, c, tol) => {
      const k = window.kittConsole;
      if (!k || !k.robotLoaded || k.lastUtime !== u) return false;
      const a = k.modelJointAngles();
      if (a.length !== q.length || !a.every((x, i) => Math.abs(x - q[i]) <= tol)) return false;
      if (!c) return true;
      const s = k.contact();
      const n = Math.hypot(...c.force);
      const near = (v, w) => v.length === w.length && v.every((x, i) => Math.abs(x - w[i]) <= 1e-6);
      const world = document.getElementById('world').textContent;
      const p = k.part();
      return s.link === c.link && s.arrowVisible && near(s.arrowOrigin, c.point) &&
             near(s.arrowDirection, c.force.map((f) => f / n)) &&
             (!c.worldText || world.includes(c.worldText)) &&
             (!c.part || (p.visible && p.held === c.part.held && near(p.position, c.part.position) &&
                          p.placedVisible && near(p.placed, c.part.placed)));
    }, { timeout, polling: 50 }, utime, joints, contact, kTolerance);
  } catch (e) {
    shown = false;
  }
  const seen = await page.evaluate(() => {
    const k = window.kittConsole;
    return k ? { connected: k.connected, robotLoaded: k.robotLoaded, lastUtime: k.lastUtime,
                 frames: k.frames, modelJointAngles: k.modelJointAngles(), contact: k.contact(),
                 part: k.part(),
                 world: document.getElementById('world').textContent,
                 errors: k.errors }
             : null;
  });
  if (screenshot) await page.screenshot({ path: screenshot });
  if (!shown) { fail(`the page did not show utime ${utime} with the fed joint angles${contact ? ' and contact' : ''} within ${timeout} ms`, seen); return; }
  if (errors.length || seen.errors.length) { fail('errors on the page', { console: errors, page: seen.errors }); return; }
  console.log(`OK: utime ${seen.lastUtime}, ${seen.frames} state frames, model joint angles ${JSON.stringify(seen.modelJointAngles)}, contact ${JSON.stringify(seen.contact)}`);
}).catch((e) => { fail(String(e)); });
