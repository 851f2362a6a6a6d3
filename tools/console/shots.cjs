// kitt-console-shots: screenshots of kitt-console's views, for a session's report. Opens the
// page in Debian's headless chromium (browser.cjs) when the session starts and keeps it open
// (the plots need the stream), then:
//  - at the first contact of an execution (mode EXECUTE, ||f_e|| > kContactN): the 3-D view,
//    the plots and the whole page, of that one state (the page holds it meanwhile);
//  - when TRIGGER appears (the session ended): the learner's table and events, the operator
//    panel, and the views not taken yet (no contact: the last state);
// writes OUTDIR/shots.txt (one "FILE<TAB>caption" line per screenshot) and exits 0. On a
// failure it writes OUTDIR/not_taken.txt (one line: why) and exits 1.
// Usage: node shots.cjs URL OUTDIR TRIGGER
const fs = require('fs');
const path = require('path');
const { withPage } = require('./browser.cjs');

const [url, out, trigger] = process.argv.slice(2);
const kContactN = 10.0;         // N: a push well under way, not its onset or the estimate's noise
const kReadyTimeout = 120000;   // ms: the page connected and the robot loaded
const kTriggerPollMs = 200;

const shots = [];

function log(text) { console.log(`kitt-console-shots: ${text}`); }

async function shoot(page, file, caption, selector) {
  const target = path.join(out, file);
  if (selector === 'page') {
    await page.screenshot({ path: target });
  } else if (Array.isArray(selector)) {
    // From the first element to the last, the first scrolled to the top of its scrolling
    // side panel; within what the panel shows.
    const clip = await page.evaluate((ids) => {
      const els = ids.map((id) => document.querySelector(id));
      els[0].scrollIntoView({ block: 'start' });
      const panel = els[0].closest('aside').getBoundingClientRect();
      const boxes = els.map((e) => e.getBoundingClientRect());
      const y = Math.max(panel.top, boxes[0].top);
      const bottom = Math.min(panel.bottom, window.innerHeight, boxes[boxes.length - 1].bottom);
      return { x: panel.left, y, width: panel.width, height: Math.max(1, bottom - y) };
    }, selector);
    await page.screenshot({ path: target, clip });
  } else {
    const el = await page.$(selector);
    await el.screenshot({ path: target });
  }
  shots.push([file, caption]);
  log(`${target}: ${caption}`);
}

function triggered() {
  return new Promise((resolve) => {
    const poll = () => (fs.existsSync(trigger) ? resolve() : setTimeout(poll, kTriggerPollMs));
    poll();
  });
}

async function main() {
  fs.mkdirSync(out, { recursive: true });
  await withPage(url, async (page, errors) => {
    await page.waitForFunction(() => window.kittConsole && window.kittConsole.connected &&
                                     window.kittConsole.robotLoaded, { timeout: kReadyTimeout, polling: 100 });
    log(`watching ${url}`);
    const utime = () => page.evaluate(() => (window.kittConsole.lastUtime * 1e-6).toFixed(2));
    let contact = null;  // the contact shots, once started
    let ended = false;
    // The page holds the state it was judged on (kittConsole.held) until its shots are taken,
    // so that the pictures and their caption show the same moment.
    page.waitForFunction((n) => {
      const k = window.kittConsole;
      const c = k.lastState && k.lastState.controller;
      k.held = !!c && c.mode === 'EXECUTE' && c.force_norm > n && k.contact().arrowVisible;
      return k.held;
    }, { timeout: 0, polling: 50 }, kContactN).then(() => {
      if (ended) return null;
      contact = (async () => {
        await page.waitForFunction(() => window.kittConsole.panelsUtime === window.kittConsole.lastUtime,
                                   { timeout: 10000, polling: 20 });
        const t = await utime();
        const c = await page.evaluate(() => window.kittConsole.lastState.controller);
        const what = `at t = ${t} s, a contact on ${c.contact_link} (||f_e|| ${c.force_norm.toFixed(1)} N) during ${c.primitive} v${c.primitive_version}`;
        await shoot(page, 'console_view.png', `the 3-D view ${what}`, '#view');
        await shoot(page, 'console_plots.png', `the plots (stack weights, ||f_e||, errors) ${what}`, 'footer');
        await shoot(page, 'console_page.png', `the whole page ${what}`, 'page');
        await page.evaluate(() => { window.kittConsole.held = false; });
      })();
      return contact;
    }).catch(() => null);
    await triggered();
    ended = true;
    if (contact) await contact;
    const t = await utime();
    if (!contact) {
      await shoot(page, 'console_view.png', `the 3-D view at the end, t = ${t} s (no contact during an execution was seen)`, '#view');
      await shoot(page, 'console_plots.png', `the plots at the end, t = ${t} s`, 'footer');
      await shoot(page, 'console_page.png', `the whole page at the end, t = ${t} s`, 'page');
    }
    await shoot(page, 'console_learner.png', `the learner's table and events at the end, t = ${t} s`, ['#learner-title', '#events']);
    await shoot(page, 'console_panel.png', 'the operator panel', '#panel');
    const pageErrors = await page.evaluate(() => window.kittConsole.errors);
    if (errors.length || pageErrors.length) log(`errors on the page: ${JSON.stringify({ console: errors, page: pageErrors })}`);
  });
  fs.writeFileSync(path.join(out, 'shots.txt'), shots.map(([f, c]) => `${f}\t${c}`).join('\n') + '\n');
}

main().catch((e) => {
  const why = String(e && e.message ? e.message : e).split('\n')[0];
  log(`failed: ${why}`);
  try {
    fs.mkdirSync(out, { recursive: true });
    fs.writeFileSync(path.join(out, 'not_taken.txt'), `kitt-console-shots failed: ${why}\n`);
  } catch (_) { /* the message above is all there is */ }
  process.exitCode = 1;
});
