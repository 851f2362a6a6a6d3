// What kitt-console's browser checks share: Debian's chromium headless with WebGL through
// SwiftShader (puppeteer-core), the page opened with its console errors collected, and FAIL/OK
// reporting (exit code 1 on FAIL).
const puppeteer = require('puppeteer-core');

const kLoadTimeout = 60000;  // ms for the page to load (a loaded machine)

function fail(why, extra) {
  console.log(`FAIL: ${why}`);
  if (extra) console.log(JSON.stringify(extra));
  process.exitCode = 1;
}

// Runs body(page, errors) on URL in a fresh browser of VIEWPORT ({width, height}); errors:
// console errors and page errors.
async function withPage(url, body, viewport = { width: 1280, height: 800 }) {
  const browser = await puppeteer.launch({
    executablePath: process.env.KITT_CHROMIUM || '/usr/bin/chromium',
    headless: true,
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

module.exports = { fail, withPage, kLoadTimeout };
