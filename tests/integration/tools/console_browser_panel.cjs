// kitt-console's operator panel and its following of the bus, in a real browser (see
// console_browser_lib.cjs).
// Usage: node console_browser_panel.cjs URL operator TIMEOUT_MS [SCREENSHOT.png]
//   with a receiver on the bus that takes STOP and refuses EXECUTE of "nope" (the test's): STOP
//   by the button, by Space and by Esc in a text field (not by Space there) each shows TAKEN;
//   execute nope shows REFUSED with the receiver's reason; fi = -1 is not sent (the limit shown).
//   Prints "OK: " and the panel's replies as JSON.
// Usage: node console_browser_panel.cjs URL follow STEPS TIMEOUT_MS
//   waits until the model has drawn STEPS different values of joint 1 after the robot loaded,
//   prints "DRAWN: " and the page's kittConsole.drawn ({utime, q, wall_ms} of each state's first
//   draw) as JSON; the test compares the wall times with those of the publishes.
// Usage: node console_browser_panel.cjs URL live LINK FORCE_JSON TIMEOUT_MS [SCREENSHOT.png]
//   against the real kitt-controller: TEACH from the panel shown TAKEN and the page in mode
//   TEACH with no f_e arrow, then "READY" is printed (the test pushes LINK with the simulator's
//   SIM_PUSH of FORCE_JSON, N, world); the arrow shown on LINK, highlighted, at the controller's
//   contact point and along the push (cosine > kAlong), "ARROW" and what was shown printed;
//   then STOP clicked, shown TAKEN with the controller's reply, and the page in mode IDLE.
// Exit 0 when all holds; 1 with the reason otherwise.
const { fail, withPage } = require('./console_browser_lib.cjs');

const [url, mode, ...rest] = process.argv.slice(2);

async function ready(page, timeout) {
  try {
    await page.waitForFunction(() => {
      const k = window.kittConsole;
      return k && k.connected && k.robotLoaded && document.getElementById('param-fi');
    }, { timeout, polling: 50 });
  } catch (e) {
    const k = await page.evaluate(() => window.kittConsole && {
      connected: window.kittConsole.connected, robotLoaded: window.kittConsole.robotLoaded,
      frames: window.kittConsole.frames, errors: window.kittConsole.errors });
    throw new Error(`the page was not ready within ${timeout} ms: ${JSON.stringify(k)}`);
  }
}

// Waits until the panel has N replies with TEXT and STATUS; returns the last.
async function replyShown(page, text, status, n, timeout) {
  const h = await page.waitForFunction((t, s, count) => {
    const r = window.kittConsole.replies().filter((x) => x.text === t && x.status === s);
    return r.length >= count ? r[r.length - 1] : null;
  }, { timeout, polling: 50 }, text, status, n);
  return h.jsonValue();
}

async function operator(page, errors, timeout, screenshot) {
  await ready(page, timeout);
  let step = 'STOP button';
  try {
    await page.click('#stop');
    await replyShown(page, 'stop', 'taken', 1, timeout);
    step = 'Space';
    await page.keyboard.press('Space');
    await replyShown(page, 'stop', 'taken', 2, timeout);
    step = 'Space in the primitive field (must type, not stop), then Esc there';
    await page.click('#primitive-name', { clickCount: 3 });
    await page.keyboard.type('no pe');
    await page.keyboard.press('Escape');
    await replyShown(page, 'stop', 'taken', 3, timeout);
    const typed = await page.$eval('#primitive-name', (e) => e.value);
    if (typed !== 'no pe') throw new Error(`the field holds '${typed}'`);
    step = 'execute nope';
    await page.click('#primitive-name', { clickCount: 3 });
    await page.keyboard.type('nope');
    await page.click('#cmd-execute');
    const refused = await replyShown(page, 'execute nope', 'refused', 1, timeout);
    const li = await page.$eval(`#replies li.reply.bad`, (e) => e.textContent);
    if (!li.includes('REFUSED') || !li.includes("unknown primitive 'nope'")) {
      throw new Error(`the refusal reads '${li}' (${JSON.stringify(refused)})`);
    }
    step = 'fi = -1';
    await page.type('#param-fi', '-1');
    await page.click('#cmd-set');
    const note = await page.$eval('#param-note', (e) => e.textContent);
    if (note !== 'not sent: fi = -1: expected a finite value >= 0 N') throw new Error(`the note reads '${note}'`);
  } catch (e) {
    const seen = await page.evaluate(() => ({ replies: window.kittConsole.replies(),
      list: document.getElementById('replies').textContent }));
    fail(`${step}: ${e.message}`, seen);
    return;
  }
  // Space in the field stopped nothing: exactly three STOPs were taken.
  const replies = await page.evaluate(() => window.kittConsole.replies());
  const stops = replies.filter((r) => r.text === 'stop' && r.status === 'taken').length;
  if (screenshot) await page.screenshot({ path: screenshot });
  if (stops !== 3) { fail(`${stops} STOPs taken, expected 3`, replies); return; }
  if (replies.some((r) => r.text.startsWith('set'))) { fail('a set command was sent', replies); return; }
  const pageErrors = await page.evaluate(() => window.kittConsole.errors);
  if (errors.length || pageErrors.length) { fail('errors on the page', { console: errors, page: pageErrors }); return; }
  console.log(`OK: ${JSON.stringify(replies)}`);
}

async function follow(page, errors, steps, timeout) {
  await ready(page, timeout);
  const after = await page.evaluate(() => performance.timeOrigin + performance.now());
  try {
    await page.waitForFunction((t0, n) => {
      const seen = new Set(window.kittConsole.drawn.filter((d) => d.wall_ms > t0).map((d) => d.q[0]));
      return seen.size >= n;
    }, { timeout, polling: 100 }, after, steps);
  } catch (e) {
    fail(`the model did not draw ${steps} values of joint 1 within ${timeout} ms`,
         await page.evaluate(() => window.kittConsole.drawn.slice(-5)));
    return;
  }
  const drawn = await page.evaluate(() => window.kittConsole.drawn);
  const pageErrors = await page.evaluate(() => window.kittConsole.errors);
  if (errors.length || pageErrors.length) { fail('errors on the page', { console: errors, page: pageErrors }); return; }
  console.log(`DRAWN: ${JSON.stringify(drawn.filter((d) => d.wall_ms > after))}`);
}

const kAlong = 0.9;  // the estimate's direction against the push's (cosine)

async function live(page, errors, link, force, timeout, screenshot) {
  await ready(page, timeout);
  const mode = (m) => page.waitForFunction((want) => document.getElementById('mode').textContent === want,
                                          { timeout, polling: 50 }, m);
  let step = 'teach';
  try {
    await page.click('#cmd-teach');
    await replyShown(page, 'teach', 'taken', 1, timeout);
    step = 'mode TEACH, no arrow';
    await mode('TEACH');
    await page.waitForFunction(() => !window.kittConsole.contact().arrowVisible, { timeout, polling: 50 });
    console.log('READY');
    step = `the f_e arrow on ${link} along ${JSON.stringify(force)}`;
    const h = await page.waitForFunction((l, f, along) => {
      const k = window.kittConsole;
      const s = k.contact();
      const c = k.lastState && k.lastState.controller;
      if (!c || !s.arrowVisible || s.link !== l || !s.linkHighlighted) return null;
      const n = Math.hypot(...f);
      const cos = s.arrowDirection.reduce((a, x, i) => a + x * f[i] / n, 0);
      const at = s.arrowOrigin.every((x, i) => Math.abs(x - c.contact_point[i]) <= 1e-9);
      return cos > along && at ? { ...s, cos, force_external: c.force_external, mode: c.mode } : null;
    }, { timeout, polling: 20 }, link, force, kAlong);
    console.log(`ARROW ${JSON.stringify(await h.jsonValue())}`);
    if (screenshot) await page.screenshot({ path: screenshot });
    step = 'STOP';
    await page.click('#stop');
    const r = await replyShown(page, 'stop', 'taken', 1, timeout);
    if (!r.replies.some((x) => x.receiver === 'controller' && x.result === 'TAKEN')) {
      throw new Error(`no TAKEN of the controller in ${JSON.stringify(r)}`);
    }
    const li = await page.$eval('#replies li.reply.ok', (e) => e.textContent);
    if (!li.startsWith('stop: TAKEN')) throw new Error(`the reply reads '${li}'`);
    step = 'mode IDLE after STOP';
    await mode('IDLE');
  } catch (e) {
    const seen = await page.evaluate(() => ({ replies: window.kittConsole.replies(),
      contact: window.kittConsole.contact(), mode: document.getElementById('mode').textContent,
      controller: window.kittConsole.lastState && window.kittConsole.lastState.controller }));
    fail(`${step}: ${e.message}`, seen);
    return;
  }
  const pageErrors = await page.evaluate(() => window.kittConsole.errors);
  if (errors.length || pageErrors.length) { fail('errors on the page', { console: errors, page: pageErrors }); return; }
  console.log(`OK: ${JSON.stringify(await page.evaluate(() => window.kittConsole.replies()))}`);
}

// follow: a smaller view (SwiftShader draws on the CPU, which the test shares): the lag measured
// is the bridge's and the page's, not the software rasterizer's.
const viewport = mode === 'follow' ? { width: 800, height: 500 } : { width: 1280, height: 800 };
withPage(url, async (page, errors) => {
  if (mode === 'operator') await operator(page, errors, Number(rest[0]), rest[1]);
  else if (mode === 'follow') await follow(page, errors, Number(rest[0]), Number(rest[1]));
  else if (mode === 'live') await live(page, errors, rest[0], JSON.parse(rest[1]), Number(rest[2]), rest[3]);
  else fail(`unknown mode '${mode}'`);
}, viewport).catch((e) => { fail(String(e)); });
