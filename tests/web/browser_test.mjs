// SPDX-License-Identifier: MIT
// Real-browser test of glossyd's operator page: flies a short paced simulated mission with the
// status server on a free port, opens the page in Debian's Chromium (headless, fresh profile, no
// network beyond glossyd) and checks it while the mission runs and after it ended.
//
//   node tests/web/browser_test.mjs --glossyd PATH --out DIR [--chromium PATH] [--cwd DIR]
//       [--timeout S] [--min-candidates N] [--config-args ARG...]
//
// glossyd runs in --cwd (default: the repository root, where the default configuration's relative
// paths such as config/worlds/tank.json resolve).
// Every argument after --config-args goes to glossyd after the test's own options (for example
// --config-args --set policy.method=no_revisit). DIR gets the screenshots (page.png,
// page-running.png) and glossyd's output directory (DIR/mission). Exit 0 on pass, 1 on failure,
// 2 on a usage error.

import {spawn} from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import process from 'node:process';
import {fileURLToPath} from 'node:url';

import puppeteer from 'puppeteer-core';

const USAGE = 'usage: node browser_test.mjs --glossyd PATH --out DIR [--chromium PATH] [--cwd DIR] ' +
    '[--timeout S] [--min-candidates N] [--config-args ARG...]';
const REPO_ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');

const SUBMAPS = 5;
const PORT_TIMEOUT_MS = 30000;
const REFRESH_TIMEOUT_MS = 10000;

// ---- arguments ----------------------------------------------------------------------------------

function parseArgs(argv) {
  const o = {glossyd: '', out: '', chromium: process.env.CHROMIUM || '/usr/bin/chromium', timeoutS: 120,
             cwd: REPO_ROOT, extra: [], minCandidates: 0};
  for (let i = 0; i < argv.length; ++i) {
    const a = argv[i];
    const value = () => {
      if (i + 1 >= argv.length) usage(a + ' needs a value');
      return argv[++i];
    };
    if (a === '--config-args') {
      o.extra = argv.slice(i + 1);
      break;
    } else if (a === '--glossyd') {
      o.glossyd = value();
    } else if (a === '--out') {
      o.out = value();
    } else if (a === '--cwd') {
      o.cwd = path.resolve(value());
    } else if (a === '--chromium') {
      o.chromium = value();
    } else if (a === '--min-candidates') {
      o.minCandidates = Number(value());
      if (!(Number.isInteger(o.minCandidates) && o.minCandidates >= 0)) usage('--min-candidates needs a count');
    } else if (a === '--timeout') {
      o.timeoutS = Number(value());
      if (!(o.timeoutS > 0)) usage('--timeout needs a positive number of seconds');
    } else if (a === '--help' || a === '-h') {
      console.log(USAGE);
      process.exit(0);
    } else {
      usage('unknown argument ' + JSON.stringify(a));
    }
  }
  if (!o.glossyd) usage('--glossyd is required');
  if (!o.out) usage('--out is required');
  // A path with a slash is taken from the caller's directory (glossyd runs in --cwd).
  if (o.glossyd.includes('/')) o.glossyd = path.resolve(o.glossyd);
  o.out = path.resolve(o.out);
  return o;
}

function usage(msg) {
  console.error('browser_test: ' + msg + '\n' + USAGE);
  process.exit(2);
}

// ---- small helpers ------------------------------------------------------------------------------

class TestFailure extends Error {}

function fail(msg) {
  throw new TestFailure(msg);
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function log(msg) {
  console.log('browser_test: ' + msg);
}

/** GET url and parse JSON; resolves {status, body} (body null when not JSON). */
function httpJson(url, timeoutMs = 5000) {
  return new Promise((resolve, reject) => {
    const req = http.get(url, {timeout: timeoutMs}, (res) => {
      const chunks = [];
      res.on('data', (c) => chunks.push(c));
      res.on('end', () => {
        const text = Buffer.concat(chunks).toString('utf8');
        let body = null;
        try {
          body = JSON.parse(text);
        } catch {
          body = null;
        }
        resolve({status: res.statusCode, headers: res.headers, body, text});
      });
      res.on('error', reject);
    });
    req.on('timeout', () => req.destroy(new Error('no answer in ' + timeoutMs + ' ms from ' + url)));
    req.on('error', reject);
  });
}

async function getOk(url) {
  const r = await httpJson(url);
  if (r.status !== 200 || r.body === null) fail(url + ': HTTP ' + r.status + ', ' + r.text.slice(0, 200));
  return r.body;
}

/** Polls fn() every intervalMs until it returns a truthy value; fails with what() after timeoutMs. */
async function waitFor(fn, timeoutMs, what, intervalMs = 200) {
  const end = Date.now() + timeoutMs;
  let last;
  for (;;) {
    try {
      last = await fn();
      if (last) return last;
    } catch (e) {
      if (e instanceof TestFailure) throw e;
      last = e;
    }
    if (Date.now() > end) {
      fail('timed out after ' + timeoutMs / 1000 + ' s waiting for ' + (typeof what === 'function' ? what() : what) +
           (last instanceof Error ? ' (last error: ' + last.message + ')' : ''));
    }
    await sleep(intervalMs);
  }
}

/** The page's number formatting (app.js): null and non-finite as an em dash. */
function fixed(v, digits) {
  return typeof v === 'number' && Number.isFinite(v) ? v.toFixed(digits) : '—';
}

// ---- glossyd ------------------------------------------------------------------------------------

function startGlossyd(opts, missionDir) {
  const args = ['--hal', 'sim', '--out', missionDir, '--submaps', String(SUBMAPS), '--time-scale', '10',
                '--linger', '60', '--quiet', '--set', 'web.port=0', ...opts.extra];
  log('starting ' + opts.glossyd + ' ' + args.join(' ') + ' (in ' + opts.cwd + ')');
  const child = spawn(opts.glossyd, args, {cwd: opts.cwd, stdio: ['ignore', 'pipe', 'pipe']});
  const g = {child, stderr: '', stdout: '', exit: null, url: null};
  g.exited = new Promise((resolve) => {
    child.on('exit', (code, signal) => {
      g.exit = {code, signal};
      resolve(g.exit);
    });
    child.on('error', (e) => {
      g.exit = {code: null, signal: null, error: e};
      resolve(g.exit);
    });
  });
  child.stdout.on('data', (c) => {
    g.stdout = (g.stdout + c.toString('utf8')).slice(-20000);
  });
  child.stderr.on('data', (c) => {
    g.stderr = (g.stderr + c.toString('utf8')).slice(-20000);
    const m = /^glossyd: status at (http:\/\/127\.0\.0\.1:(\d+)\/)\s*$/m.exec(g.stderr);
    if (m && !g.url) g.url = m[1];
  });
  return g;
}

function tail(text, lines = 20) {
  const t = text.trimEnd().split('\n').slice(-lines).join('\n');
  return t ? t.replace(/^/gm, '  | ') : '  | (nothing)';
}

async function waitForPort(g) {
  const end = Date.now() + PORT_TIMEOUT_MS;
  while (!g.url) {
    if (g.exit) {
      fail('glossyd exited (' + describeExit(g.exit) + ') before it printed "glossyd: status at http://127.0.0.1:PORT/"; ' +
           'its stderr ends with:\n' + tail(g.stderr));
    }
    if (Date.now() > end) {
      fail('glossyd did not print "glossyd: status at http://127.0.0.1:PORT/" within ' + PORT_TIMEOUT_MS / 1000 +
           ' s; its stderr ends with:\n' + tail(g.stderr));
    }
    await sleep(50);
  }
  return g.url;
}

function describeExit(e) {
  if (!e) return 'still running';
  if (e.error) return 'could not start: ' + e.error.message;
  return e.signal ? 'signal ' + e.signal : 'exit code ' + e.code;
}

// ---- Chromium -----------------------------------------------------------------------------------

async function launchBrowser(opts, profileDir) {
  if (!fs.existsSync(opts.chromium)) fail('no Chromium at ' + opts.chromium + ' (apt-get install chromium, or set CHROMIUM)');
  const args = [
    '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--disable-default-apps', '--disable-extensions', '--no-default-browser-check', '--metrics-recording-only',
    '--disable-features=Translate,OptimizationHints,MediaRouter',
  ];
  if (typeof process.getuid === 'function' && process.getuid() === 0) args.push('--no-sandbox');
  return puppeteer.launch({
    executablePath: opts.chromium,
    headless: true,
    userDataDir: profileDir,
    args,
    timeout: 30000,
    protocolTimeout: 30000,
    defaultViewport: {width: 1280, height: 900},
  });
}

/** Hooks the page's diagnostics into `seen` and aborts every request that is not to origin. */
async function instrument(page, originOf, seen) {
  page.on('console', (msg) => {
    const type = msg.type();
    const loc = msg.location && msg.location();
    const where = loc && loc.url ? ' (' + loc.url + (loc.lineNumber !== undefined ? ':' + loc.lineNumber : '') + ')' : '';
    if (type === 'error') seen.consoleErrors.push(msg.text() + where);
    else if (type === 'warn' || type === 'warning') seen.consoleWarnings.push(msg.text() + where);
  });
  page.on('pageerror', (e) => seen.pageErrors.push(e && e.stack ? e.stack : String(e)));
  page.on('requestfailed', (req) => {
    const f = req.failure();
    seen.failedRequests.push(req.method() + ' ' + req.url() + ': ' + (f ? f.errorText : 'failed'));
  });
  page.on('response', (res) => {
    if (res.status() >= 400) seen.httpErrors.push(res.request().method() + ' ' + res.url() + ': HTTP ' + res.status());
  });
  await page.setRequestInterception(true);
  page.on('request', (req) => {
    const url = req.url();
    const origin = originOf();
    if (origin && (url === origin || url.startsWith(origin + '/'))) {
      req.continue();
    } else {
      seen.blockedRequests.push(req.method() + ' ' + url);
      req.abort('blockedbyclient');
    }
  });
  // CSP violations also reach the console as errors; this records them even if that changes.
  await page.evaluateOnNewDocument(() => {
    window.__cspViolations = [];
    document.addEventListener('securitypolicyviolation', (e) => {
      window.__cspViolations.push(e.violatedDirective + ' blocked ' + (e.blockedURI || 'inline') +
                                  ' at ' + e.sourceFile + ':' + e.lineNumber);
    });
  });
}

async function bodyState(page) {
  return page.evaluate(() => ({
    updated: Number(document.body.dataset.updated || 0),
    historyVersion: Number(document.body.dataset.historyVersion || -1),
    mapVersion: Number(document.body.dataset.mapVersion || -1),
    refreshes: Number(document.body.dataset.refreshes || 0),
    mode: document.body.dataset.mode || '',
  }));
}

async function chartState(page) {
  return page.evaluate(() => {
    const out = {chartJs: typeof window.Chart === 'function', ur: null, map: null};
    if (!out.chartJs) return out;
    const ur = window.Chart.getChart('ur-chart');
    const map = window.Chart.getChart('map-chart');
    if (ur) {
      const ds = ur.data.datasets;
      out.ur = {
        points: ds[0].data.length,
        xs: ds[0].data.map((p) => (p && typeof p === 'object' ? p.x : null)),
        yScale: ur.options.scales.y.type,
        datasets: ds.map((d) => ({label: d.label, points: d.data.length})),
      };
    }
    if (map) {
      out.map = {
        type: map.config.type,
        datasets: map.data.datasets.map((d) => ({label: d.label, points: d.data.length})),
      };
    }
    return out;
  });
}

async function candidateRows(page) {
  return page.$$eval('#candidates tbody tr', (rows) => rows.map((r) => ({
    submap: r.hasAttribute('data-submap') ? r.getAttribute('data-submap') : null,
    chosen: r.getAttribute('data-chosen'),
    cells: Array.from(r.cells).map((c) => c.textContent.trim()),
    text: r.textContent.trim(),
  })));
}

// ---- checks -------------------------------------------------------------------------------------

function checkCandidates(rows, decision, problems) {
  const cands = Array.isArray(decision.candidates) ? decision.candidates : [];
  if (cands.length === 0) {
    if (rows.length !== 1 || rows[0].submap !== null) {
      problems.push('candidate table: expected one "none" row without data-submap, got ' + JSON.stringify(rows));
    } else if (typeof decision.none_reason === 'string' && decision.none_reason &&
               !rows[0].text.includes(decision.none_reason)) {
      problems.push('candidate table: the none row ' + JSON.stringify(rows[0].text) + ' does not say the none_reason ' +
                    JSON.stringify(decision.none_reason));
    }
    return;
  }
  const gotIds = rows.map((r) => r.submap);
  const wantIds = cands.map((c) => String(c.submap));
  if (JSON.stringify(gotIds) !== JSON.stringify(wantIds)) {
    problems.push('candidate table: submaps ' + JSON.stringify(gotIds) + ', /api/status has ' + JSON.stringify(wantIds));
    return;
  }
  cands.forEach((c, i) => {
    const want = [String(c.submap), fixed(c.glossy_score, 3), fixed(c.u_k, 3), fixed(c.gain_k, 3), fixed(c.p_k, 3),
                  fixed(c.path_length_m, 1), c.chosen === true ? 'yes' : 'no'];
    const got = rows[i].cells;
    if (JSON.stringify(got) !== JSON.stringify(want)) {
      problems.push('candidate table row ' + i + ': ' + JSON.stringify(got) + ', expected ' + JSON.stringify(want));
    }
    if (rows[i].chosen !== String(c.chosen === true)) {
      problems.push('candidate table row ' + i + ': data-chosen ' + rows[i].chosen + ', expected ' + (c.chosen === true));
    }
  });
}

// ---- the test -----------------------------------------------------------------------------------

async function run(opts, ctx) {
  const outDir = path.resolve(opts.out);
  fs.mkdirSync(outDir, {recursive: true});
  const missionDir = path.join(outDir, 'mission');
  fs.rmSync(missionDir, {recursive: true, force: true});
  const shot = path.join(outDir, 'page.png');
  fs.rmSync(shot, {force: true});

  // Chromium first, so that the page is up early in the short mission.
  ctx.profileDir = fs.mkdtempSync(path.join(os.tmpdir(), 'glossy-chromium-'));
  ctx.browser = await launchBrowser(opts, ctx.profileDir);
  log('browser ' + (await ctx.browser.version()));
  const page = await ctx.browser.newPage();
  await instrument(page, () => ctx.origin, ctx.seen);

  ctx.glossyd = startGlossyd(opts, missionDir);
  const url = await waitForPort(ctx.glossyd);
  const origin = url.replace(/\/$/, '');
  ctx.origin = origin;
  log('glossyd (pid ' + ctx.glossyd.child.pid + ') serves ' + url);

  // The server answers the API once the mission published its first status.
  await waitFor(async () => {
    if (ctx.glossyd.exit) fail('glossyd exited (' + describeExit(ctx.glossyd.exit) + '):\n' + tail(ctx.glossyd.stderr));
    for (const p of ['/api/status', '/api/history', '/api/map']) {
      const r = await httpJson(origin + p);
      if (r.status !== 200 || r.body === null) return false;
    }
    return true;
  }, 20000, 'glossyd to answer /api/status, /api/history and /api/map');
  const pageHead = await new Promise((resolve, reject) => {
    http.get(origin + '/', (res) => {
      res.resume();
      resolve(res.headers);
    }).on('error', reject);
  });
  const csp = pageHead['content-security-policy'] || '';
  if (!/script-src 'self'/.test(csp) || /unsafe-inline|unsafe-eval/.test(csp)) {
    fail('GET / has no strict Content-Security-Policy header: ' + JSON.stringify(csp));
  }

  // ---- while the mission runs ----
  await page.goto(url, {waitUntil: 'load', timeout: 20000});
  const compat = await page.evaluate(() => document.compatMode);
  if (compat !== 'CSS1Compat') ctx.problems.push('the page renders in quirks mode (' + compat + ')');
  await waitFor(async () => (await bodyState(page)).refreshes >= 1, REFRESH_TIMEOUT_MS, 'the page\'s first refresh');

  let running = null;
  await waitFor(async () => {
    const s = await getOk(origin + '/api/status');
    if (s.mission.mode === 'done') {
      fail('the mission ended (submaps ' + s.mission.submaps + ') before it was seen running with 2 or more ' +
           'submaps; the page could not be tested on a running mission');
    }
    if (s.mission.submaps >= 2) running = s;
    return running;
  }, 40000, 'a running mission with 2 or more submaps (/api/status mission.submaps)', 100);
  log('mission running: submaps ' + running.mission.submaps + '/' + running.mission.target_submaps + ', mode ' +
      running.mission.mode + ', status version ' + running.version);
  const before = await bodyState(page);
  let refreshed = null;
  await waitFor(async () => {
    const b = await bodyState(page);
    if (b.updated !== before.updated && b.refreshes > before.refreshes) refreshed = b;
    return refreshed;
  }, REFRESH_TIMEOUT_MS, 'the page to refresh (body data-updated ' + before.updated + ' to change)', 100);
  if (refreshed.mode === 'done') {
    ctx.problems.push('the page\'s refresh during the mission already showed mode "done" (mission too short to test it running)');
  } else {
    log('page refreshed on the running mission: version ' + before.updated + ' -> ' + refreshed.updated + ', mode ' +
        refreshed.mode);
  }
  await page.screenshot({path: path.join(outDir, 'page-running.png'), fullPage: true});

  // ---- after the mission ended (the server lingers) ----
  const done = await waitFor(async () => {
    if (ctx.glossyd.exit) fail('glossyd exited (' + describeExit(ctx.glossyd.exit) + ') instead of lingering:\n' + tail(ctx.glossyd.stderr));
    const s = await getOk(origin + '/api/status');
    return s.mission.mode === 'done' ? s : null;
  }, 60000, 'the mission to end (/api/status mission.mode "done")');
  log('mission done: submaps ' + done.mission.submaps + ', end_reason ' + JSON.stringify(done.mission.end_reason));
  const afterDone = await bodyState(page);
  let status;
  let history;
  let map;
  await waitFor(async () => {
    const b = await bodyState(page);
    if (b.refreshes <= afterDone.refreshes) return false;
    status = await getOk(origin + '/api/status');
    history = await getOk(origin + '/api/history');
    map = await getOk(origin + '/api/map');
    return b.updated === status.version && b.historyVersion === history.version && b.mapVersion === map.version;
  }, REFRESH_TIMEOUT_MS, () => 'the page to show the final status, history and map versions', 200);

  // U_r chart: one point per completed submap.
  const charts = await chartState(page);
  const kept = history.submaps.length;
  if (!charts.chartJs) fail('Chart.js did not load on the page (window.Chart missing)');
  if (!charts.ur) fail('no Chart.js chart on canvas#ur-chart');
  if (!charts.map) fail('no Chart.js chart on canvas#map-chart');
  if (charts.ur.points !== kept) {
    ctx.problems.push('U_r chart has ' + charts.ur.points + ' points, /api/history has ' + kept + ' submaps');
  }
  if (kept + history.not_kept !== status.mission.submaps) {
    ctx.problems.push('/api/history has ' + kept + ' submaps (+' + history.not_kept + ' not kept) but /api/status ' +
                      'mission.submaps is ' + status.mission.submaps);
  }
  if (status.mission.submaps !== status.mission.target_submaps && status.mission.end_reason === 'submaps') {
    ctx.problems.push('/api/status: end_reason "submaps" but ' + status.mission.submaps + ' of ' +
                      status.mission.target_submaps + ' submaps');
  }
  const wantXs = history.submaps.map((p) => p.submap);
  if (JSON.stringify(charts.ur.xs) !== JSON.stringify(wantXs)) {
    ctx.problems.push('U_r chart x values ' + JSON.stringify(charts.ur.xs) + ', /api/history submaps ' + JSON.stringify(wantXs));
  }
  if (charts.ur.yScale !== 'logarithmic') ctx.problems.push('U_r chart y axis is ' + charts.ur.yScale + ', not logarithmic');

  // Candidate table against /api/status decision.
  const rows = await candidateRows(page);
  checkCandidates(rows, status.decision, ctx.problems);

  // Top view: has data; occupied cells and trajectory match the API.
  const mapPoints = charts.map.datasets.reduce((a, d) => a + d.points, 0);
  const occupiedCells = Array.isArray(map.occupied) ? map.occupied.filter((c) => c > 0).length : 0;
  if (mapPoints === 0) ctx.problems.push('the top-view chart has no data');
  if (charts.map.datasets[0].points !== occupiedCells) {
    ctx.problems.push('top view shows ' + charts.map.datasets[0].points + ' occupied cells, /api/map has ' + occupiedCells);
  }
  if (charts.map.datasets[1].points !== kept) {
    ctx.problems.push('top view estimated trajectory has ' + charts.map.datasets[1].points + ' points, /api/history ' + kept);
  }

  // Header.
  const header = await page.evaluate(() => ({
    mode: document.getElementById('f-mode').textContent,
    submaps: document.getElementById('f-submaps').textContent,
    end: document.getElementById('f-end-box').hidden ? null : document.getElementById('f-end').textContent,
    conn: document.getElementById('conn').textContent,
  }));
  if (header.mode !== 'done') ctx.problems.push('header mode ' + JSON.stringify(header.mode) + ', expected "done"');
  const wantSubmaps = status.mission.submaps + ' / ' + status.mission.target_submaps;
  if (header.submaps !== wantSubmaps) {
    ctx.problems.push('header submaps ' + JSON.stringify(header.submaps) + ', expected ' + JSON.stringify(wantSubmaps));
  }
  if (header.end === null) ctx.problems.push('header does not show the end reason of a finished mission');
  if (!header.conn.startsWith('live')) ctx.problems.push('connection badge says ' + JSON.stringify(header.conn));

  // The linger contract: the outputs are written before the server shows "done".
  if (!fs.existsSync(path.join(missionDir, 'metrics.json'))) {
    ctx.problems.push('mode is "done" but ' + path.join(missionDir, 'metrics.json') + ' was not written');
  }

  const candidateCount = (status.decision.candidates || []).length;
  if (candidateCount < ctx.opts.minCandidates) {
    ctx.problems.push('the last decision has ' + candidateCount + ' candidates, fewer than --min-candidates ' +
                      ctx.opts.minCandidates + ' (the table comparison would check no row)');
  }
  ctx.seen.cspViolations.push(...(await page.evaluate(() => window.__cspViolations || [])));
  await page.screenshot({path: shot, fullPage: true});
  ctx.screenshot = shot;
  ctx.summary = {
    points: charts.ur.points,
    submaps: status.mission.submaps,
    candidates: (status.decision.candidates || []).length,
    candidateRows: rows.length,
    mapCells: charts.map.datasets[0].points,
  };
}

async function cleanup(ctx) {
  const problems = [];
  if (ctx.browser) {
    const proc = ctx.browser.process();
    try {
      await Promise.race([ctx.browser.close(), sleep(10000).then(() => {
        throw new Error('browser.close() took over 10 s');
      })]);
    } catch (e) {
      problems.push('closing Chromium: ' + e.message);
      if (proc && proc.exitCode === null) proc.kill('SIGKILL');
    }
  }
  const g = ctx.glossyd;
  if (g) {
    const exitedAlready = g.exit !== null;  // The failure that stopped the test showed its stderr.
    if (!g.exit) g.child.kill('SIGTERM');
    const exit = await Promise.race([g.exited, sleep(15000).then(() => null)]);
    if (!exit) {
      problems.push('glossyd (pid ' + g.child.pid + ') did not exit within 15 s of SIGTERM; killed');
      g.child.kill('SIGKILL');
      await g.exited;
    } else if (exit.code !== 0) {
      problems.push('glossyd ended with ' + describeExit(exit) + ' (expected exit code 0)' +
                    (exitedAlready ? '' : '; its stderr ends with:\n' + tail(g.stderr)));
    }
  }
  if (ctx.profileDir) fs.rmSync(ctx.profileDir, {recursive: true, force: true});
  return problems;
}

async function main() {
  const opts = parseArgs(process.argv.slice(2));
  const ctx = {
    problems: [],
    seen: {consoleErrors: [], consoleWarnings: [], pageErrors: [], failedRequests: [], httpErrors: [],
           blockedRequests: [], cspViolations: []},
    glossyd: null, browser: null, profileDir: null, origin: null, screenshot: null, summary: null,
    opts,
  };
  let fatal = null;
  let timer;
  const overall = new Promise((_, reject) => {
    timer = setTimeout(() => reject(new TestFailure('the whole test took over ' + opts.timeoutS + ' s')),
                       opts.timeoutS * 1000);
  });
  const onSignal = (sig) => {
    fatal = fatal || new TestFailure('interrupted by ' + sig);
    cleanup(ctx).finally(() => process.exit(1));
  };
  process.once('SIGINT', onSignal);
  process.once('SIGTERM', onSignal);
  try {
    await Promise.race([run(opts, ctx), overall]);
  } catch (e) {
    fatal = e;
  } finally {
    clearTimeout(timer);
  }
  const cleanupProblems = await cleanup(ctx);

  const s = ctx.seen;
  for (const w of s.consoleWarnings) log('console warning: ' + w);
  const failures = [];
  if (fatal) failures.push(fatal instanceof TestFailure ? fatal.message : (fatal.stack || String(fatal)));
  failures.push(...ctx.problems);
  for (const e of s.consoleErrors) failures.push('console error: ' + e);
  for (const e of s.pageErrors) failures.push('page error: ' + e);
  for (const e of s.cspViolations) failures.push('CSP violation: ' + e);
  for (const e of s.blockedRequests) failures.push('request outside glossyd (aborted): ' + e);
  for (const e of s.failedRequests) {
    if (!s.blockedRequests.some((b) => e.startsWith(b + ':'))) failures.push('failed request: ' + e);
  }
  for (const e of s.httpErrors) failures.push('HTTP error: ' + e);
  failures.push(...cleanupProblems);

  const sum = ctx.summary;
  log('summary: ' + (sum ? 'U_r points ' + sum.points + ' (submaps ' + sum.submaps + '), candidates ' + sum.candidates +
      ' (' + sum.candidateRows + ' table rows), occupied cells ' + sum.mapCells : 'incomplete') +
      ', console errors ' + s.consoleErrors.length + ', warnings ' + s.consoleWarnings.length +
      ', screenshot ' + (ctx.screenshot || 'none'));
  if (failures.length) {
    for (const f of failures) console.error('browser_test: FAIL: ' + f);
    console.error('browser_test: FAILED (' + failures.length + ' problem' + (failures.length > 1 ? 's' : '') + ')');
    process.exit(1);
  }
  log('PASSED');
  process.exit(0);
}

main();
