// Debian's chromium, headless, with WebGL through SwiftShader (software rendering: no GPU
// needed), driven by puppeteer-core (from the page's package-lock.json, in the build tree:
// NODE_PATH=build/tools/console/web/node_modules). Shared by kitt-console-shots and the
// browser tests (tests/integration/tools/console_browser_lib.cjs).
const puppeteer = require('puppeteer-core');

// ms for chromium to start and for the page to load, each: deadlines against a hang, not
// performance bounds (the follow test times the page after it loaded). At load average 13 (two
// test suites and a build on two cores, 2026-12-20) a browser test took 40-143 s, one live
// test's page load passed 60 s, and one chromium start passed puppeteer's default 30 s.
const kLoadTimeout = 180000;

// Runs body(page, errors) on URL in a fresh browser of VIEWPORT ({width, height}); errors:
// console errors and page errors. The browser is KITT_CHROMIUM, else /usr/bin/chromium.
async function withPage(url, body, viewport = { width: 1280, height: 800 }) {
  const browser = await puppeteer.launch({
    executablePath: process.env.KITT_CHROMIUM || '/usr/bin/chromium',
    headless: true,
    timeout: kLoadTimeout,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
           `--window-size=${viewport.width},${viewport.height}`],
  });
  try {
    const page = await browser.newPage();
    await page.setViewport(viewport);
    const errors = [];
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.goto(url, { waitUntil: 'load', timeout: kLoadTimeout });
    await body(page, errors);
  } finally {
    await browser.close();
  }
}

module.exports = { withPage, kLoadTimeout };
