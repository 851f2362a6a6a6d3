// What kitt-console's browser checks share: the page in Debian's chromium headless
// (tools/console/browser.cjs: WebGL through SwiftShader, console errors collected), and FAIL/OK
// reporting (exit code 1 on FAIL).
const { withPage, kLoadTimeout } = require('../../../tools/console/browser.cjs');

function fail(why, extra) {
  console.log(`FAIL: ${why}`);
  if (extra) console.log(JSON.stringify(extra));
  process.exitCode = 1;
}

module.exports = { fail, withPage, kLoadTimeout };
