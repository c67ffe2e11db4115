// SPDX-License-Identifier: MIT
// glossyd's operator page: polls the status API (docs/status-api.schema.json) and draws it.
// Status and history every second, the top view every two seconds; a poll starts only after the
// previous one ended, so a slow server never gets stacked requests. Every value may be null (the
// server sends non-finite numbers as null) and every text goes into the DOM through textContent.
'use strict';

(function () {
  const STATUS_PERIOD_MS = 1000;
  const MAP_PERIOD_MS = 2000;
  const FETCH_TIMEOUT_MS = 5000;
  const STALE_SENSOR_S = 2;
  const LOST_AFTER_S = 3;  // No good answer for this long: "connection lost".
  const DASH = '—';

  const state = {
    status: null,
    history: null,
    map: null,
    lastOkMs: 0,       // Date.now() of the last good status + history answer.
    failing: false,
    error: '',
    historyError: '',
    refreshes: 0,
    mapVersionDrawn: -1,
    urChart: null,
    mapChart: null,
    cells: [],         // Occupied cells of the last top view: {x, y, c}.
    cellMax: 1,
    cellM: 0,
  };

  // ---- formatting (all null-safe) -------------------------------------------------------------

  function isNum(v) {
    return typeof v === 'number' && Number.isFinite(v);
  }
  function fixed(v, digits) {
    return isNum(v) ? v.toFixed(digits) : DASH;
  }
  function count(v) {
    return isNum(v) ? String(Math.round(v)) : DASH;
  }
  function bytes(v) {
    if (!isNum(v)) return DASH;
    const a = Math.abs(v);
    if (a < 1024) return Math.round(v) + ' B';
    if (a < 1024 * 1024) return (v / 1024).toFixed(1) + ' KiB';
    if (a < 1024 * 1024 * 1024) return (v / (1024 * 1024)).toFixed(1) + ' MiB';
    return (v / (1024 * 1024 * 1024)).toFixed(2) + ' GiB';
  }
  function duration(s) {
    if (!isNum(s)) return DASH;
    if (Math.abs(s) < 60) return s.toFixed(1) + ' s';
    const t = Math.round(s);
    const h = Math.floor(t / 3600);
    const m = Math.floor((t % 3600) / 60);
    const sec = t % 60;
    const mm = h > 0 ? String(m).padStart(2, '0') : String(m);
    return (h > 0 ? h + ':' : '') + mm + ':' + String(sec).padStart(2, '0') + ' (' + t + ' s)';
  }
  function percent(fraction, digits) {
    return isNum(fraction) ? (100 * fraction).toFixed(digits) + ' %' : DASH;
  }
  function str(v) {
    return typeof v === 'string' && v.length > 0 ? v : DASH;
  }
  function obj(v) {
    return v !== null && typeof v === 'object' && !Array.isArray(v) ? v : {};
  }
  function arr(v) {
    return Array.isArray(v) ? v : [];
  }
  /** "reason n, ..." for the reasons that counted something; "0" when none did. */
  function byReason(map) {
    const entries = Object.entries(obj(map)).filter(([, n]) => isNum(n) && n > 0);
    if (entries.length === 0) return '0';
    return entries.map(([k, n]) => k + ' ' + count(n)).join(', ');
  }
  function sumReasons(map) {
    return Object.values(obj(map)).reduce((a, n) => a + (isNum(n) ? n : 0), 0);
  }

  // ---- DOM helpers ----------------------------------------------------------------------------

  function $(id) {
    return document.getElementById(id);
  }
  function setText(id, text) {
    const e = $(id);
    if (e) e.textContent = text;
  }
  function el(tag, text, cls) {
    const e = document.createElement(tag);
    if (text !== undefined && text !== null) e.textContent = String(text);
    if (cls) e.className = cls;
    return e;
  }
  /** Fills a <dl> with [term, value, class?] triples. */
  function fillKv(id, pairs) {
    const dl = $(id);
    if (!dl) return;
    const frag = document.createDocumentFragment();
    for (const [k, v, cls] of pairs) {
      const div = el('div');
      div.append(el('dt', k), el('dd', v, cls || ''));
      frag.append(div);
    }
    dl.replaceChildren(frag);
  }
  /** Replaces a table's body with rows; each row is an array of cells (text or Node). */
  function fillTable(id, rows) {
    const tbody = document.querySelector('#' + id + ' tbody');
    if (!tbody) return;
    const frag = document.createDocumentFragment();
    for (const r of rows) frag.append(r);
    tbody.replaceChildren(frag);
  }
  function tr(cells, cls) {
    const row = el('tr', null, cls);
    for (const c of cells) {
      if (c instanceof Node) {
        const td = el('td');
        td.append(c);
        row.append(td);
      } else if (c !== null && typeof c === 'object') {
        row.append(el('td', c.text, c.cls));
      } else {
        row.append(el('td', c));
      }
    }
    return row;
  }
  function emptyRow(colspan, text) {
    const row = el('tr', null, 'empty');
    const td = el('td', text);
    td.colSpan = colspan;
    row.append(td);
    return row;
  }
  /** A <meter> for used of capacity (turns amber at 75 %, red at 90 %). */
  function gauge(used, capacity, title) {
    const m = document.createElement('meter');
    const cap = isNum(capacity) && capacity > 0 ? capacity : 1;
    m.min = 0;
    m.max = cap;
    m.low = 0.75 * cap;
    m.high = 0.9 * cap;
    m.optimum = 0;
    m.value = isNum(used) && isNum(capacity) && capacity > 0 ? Math.min(used, cap) : 0;
    m.title = title;
    return m;
  }

  /** A neutral <progress> for used of capacity. */
  function bar(used, capacity, title) {
    const p = document.createElement('progress');
    const cap = isNum(capacity) && capacity > 0 ? capacity : 1;
    p.max = cap;
    p.value = isNum(used) && isNum(capacity) && capacity > 0 ? Math.min(Math.max(used, 0), cap) : 0;
    p.title = title;
    return p;
  }

  // ---- fetching -------------------------------------------------------------------------------

  async function getJson(path) {
    const ctl = new AbortController();
    const timer = setTimeout(() => ctl.abort(), FETCH_TIMEOUT_MS);
    try {
      const r = await fetch(path, {cache: 'no-store', signal: ctl.signal});
      if (!r.ok) throw new Error(path + ': HTTP ' + r.status);
      return await r.json();
    } catch (e) {
      if (e && e.name === 'AbortError') throw new Error(path + ': no answer in ' + FETCH_TIMEOUT_MS / 1000 + ' s');
      throw e;
    } finally {
      clearTimeout(timer);
    }
  }

  function report(what, e) {
    // A rendering bug, not a server failure: say so on the console and keep polling.
    console.error('glossy page: rendering ' + what + ' failed:', e);
  }

  async function pollStatus() {
    const started = performance.now();
    const [st, hi] = await Promise.allSettled([getJson('api/status'), getJson('api/history')]);
    if (st.status === 'fulfilled') {
      state.status = obj(st.value);
      state.lastOkMs = Date.now();
      state.failing = false;
      state.error = '';
      state.refreshes += 1;
    } else {
      state.failing = true;
      state.error = errorText(st.reason);
    }
    // The history may be missing while the status is there (nothing published yet): say so, keep
    // the last one.
    state.historyError = hi.status === 'fulfilled' ? '' : errorText(hi.reason);
    if (hi.status === 'fulfilled') state.history = obj(hi.value);
    if (st.status === 'fulfilled') {
      try {
        renderStatus(state.status, state.history);
      } catch (e) {
        report('status', e);
      }
      try {
        renderCharts();
      } catch (e) {
        report('charts', e);
      }
      const b = document.body;
      b.dataset.updated = String(isNum(state.status.version) ? state.status.version : 0);
      if (hi.status === 'fulfilled') {
        b.dataset.historyVersion = String(isNum(state.history.version) ? state.history.version : 0);
      }
      b.dataset.mode = str(obj(state.status.mission).mode);
      b.dataset.refreshes = String(state.refreshes);
    }
    renderConnection();
    setTimeout(pollStatus, Math.max(100, STATUS_PERIOD_MS - (performance.now() - started)));
  }

  function errorText(e) {
    return e && e.message ? e.message : String(e);
  }

  async function pollMap() {
    const started = performance.now();
    try {
      state.map = obj(await getJson('api/map'));
      try {
        prepareCells(state.map);
        renderCharts();
      } catch (e) {
        report('top view', e);
      }
      document.body.dataset.mapVersion = String(isNum(state.map.version) ? state.map.version : 0);
    } catch (e) {
      // The status poll reports connection trouble; the top view just keeps its last picture.
    }
    setTimeout(pollMap, Math.max(100, MAP_PERIOD_MS - (performance.now() - started)));
  }

  function renderConnection() {
    const c = $('conn');
    if (!c) return;
    const ageS = state.lastOkMs ? Math.max(0, Math.round((Date.now() - state.lastOkMs) / 1000)) : -1;
    const lost = ageS < 0 ? state.failing : state.failing || ageS >= LOST_AFTER_S;
    let text;
    let cls;
    if (ageS < 0) {
      text = state.failing ? 'no connection to glossyd (' + state.error + ')' : 'connecting…';
      cls = state.failing ? 'conn conn-lost' : 'conn conn-wait';
    } else if (lost) {
      text = 'connection lost · last update ' + ageS + ' s ago' + (state.error ? ' (' + state.error + ')' : '');
      cls = 'conn conn-lost';
    } else {
      text = 'live · updated ' + ageS + ' s ago' + (state.historyError ? ' (history: ' + state.historyError + ')' : '');
      cls = 'conn conn-ok';
    }
    c.textContent = text;
    c.className = cls;
    document.body.classList.toggle('lost', lost);
  }

  // ---- header and tables ----------------------------------------------------------------------

  function renderStatus(s, h) {
    const m = obj(s.mission);
    setText('f-method', str(m.method));
    const mode = $('f-mode');
    if (mode) {
      mode.textContent = str(m.mode);
      mode.className = 'mode mode-' + (typeof m.mode === 'string' ? m.mode : 'unknown');
    }
    setText('f-submaps', count(m.submaps) + ' / ' + count(m.target_submaps));
    setText('f-scans', count(m.scans));
    setText('f-elapsed', duration(m.elapsed_s));
    setText('f-hal', str(m.hal_backend));
    const u = obj(s.uncertainty);
    const ur = $('f-ur');
    if (ur) {
      ur.textContent = fixed(u.u_r, 3);
      ur.className = isNum(u.u_r) && u.u_r > 1 ? 'warn' : '';
    }
    const dl = $('f-deadline');
    if (dl) {
      dl.textContent = fixed(m.back_end_last_s, 3) + ' s / ' + fixed(m.back_end_max_s, 3) +
          ' s vs ' + fixed(m.deadline_s, 3) + ' s';
      dl.className = isNum(m.back_end_max_s) && isNum(m.deadline_s) && m.back_end_max_s > m.deadline_s ?
          'warn' : '';
    }
    const ov = $('f-overruns');
    if (ov) {
      ov.textContent = count(m.deadline_overruns);
      ov.className = isNum(m.deadline_overruns) && m.deadline_overruns > 0 ? 'warn' : '';
    }
    const endBox = $('f-end-box');
    const ended = m.mode === 'done' || (typeof m.end_reason === 'string' && m.end_reason.length > 0);
    if (endBox) endBox.hidden = !ended;
    setText('f-end', str(m.end_reason));

    renderDecision(obj(s.decision));
    renderLoopClosures(obj(s.loop_closures));
    renderCoverage(obj(s.map));
    renderMemory(obj(s.memory));
    renderQueues(arr(s.queues));
    renderCapacities(arr(s.capacities));
    renderFaults(arr(s.faults));
    renderStages(arr(s.stages));
    renderSensors(arr(s.sensors));
    const srv = obj(s.server);
    fillKv('server', [
      ['Threads', count(srv.threads)],
      ['Requests', count(srv.requests)],
      ['Errors', count(srv.errors), srv.errors > 0 ? 'warn' : ''],
      ['Not ready', count(srv.not_ready)],
      ['Too large', count(srv.too_large), srv.too_large > 0 ? 'warn' : ''],
    ]);
    const notKept = obj(h).not_kept;
    setText('map-info', isNum(notKept) && notKept > 0 ? '(' + notKept + ' later submaps not kept)' : '');
  }

  function renderDecision(d) {
    const cands = arr(d.candidates);
    let at;
    if (!d.made) {
      at = '(no decision yet)';
    } else {
      at = '(at submap ' + count(d.at_submap) + (isNum(d.chosen_submap) ? ', chose submap ' +
          count(d.chosen_submap) : ', none chosen') + ')';
    }
    setText('dec-at', at);
    if (cands.length === 0) {
      const why = typeof d.none_reason === 'string' && d.none_reason.length > 0 ? d.none_reason :
          (d.made ? 'no candidates' : 'no decision yet');
      fillTable('candidates', [emptyRow(7, why)]);
      return;
    }
    fillTable('candidates', cands.map((raw) => {
      const c = obj(raw);
      const row = tr([
        count(c.submap),
        fixed(c.glossy_score, 3),
        fixed(c.u_k, 3),
        fixed(c.gain_k, 3),
        fixed(c.p_k, 3),
        fixed(c.path_length_m, 1),
        c.chosen === true ? 'yes' : 'no',
      ], c.chosen === true ? 'chosen' : '');
      row.dataset.submap = count(c.submap);
      row.dataset.chosen = c.chosen === true ? 'true' : 'false';
      return row;
    }));
  }

  function renderLoopClosures(lc) {
    const rejected = sumReasons(lc.rejected);
    fillKv('lc', [
      ['Attempted', count(lc.attempted)],
      ['Accepted', count(lc.accepted)],
      ['Rejected', String(rejected)],
    ]);
    const reasons = Object.entries(obj(lc.rejected));
    fillKv('lc-rejected', reasons.length ? reasons.map(([k, n]) => [k, count(n)]) : [['none', '0']]);
    const last = lc.last;
    if (last === null || typeof last !== 'object') {
      fillKv('lc-last', [['—', 'none yet']]);
      return;
    }
    fillKv('lc-last', [
      ['Submaps', count(last.from_submap) + ' → ' + count(last.to_submap)],
      ['Result', last.accepted === true ? 'accepted' : 'rejected' +
          (typeof last.reason === 'string' && last.reason ? ': ' + last.reason : ''),
       last.accepted === true ? 'ok' : 'warn'],
      ['RMSE', fixed(last.rmse_m, 3) + ' m'],
      ['Inlier ratio', fixed(last.inlier_ratio, 3)],
      ['Degeneracy', fixed(last.degeneracy, 3)],
      ['χ²', fixed(last.chi2, 3)],
      ['ICP iterations', count(last.iterations)],
    ]);
  }

  function renderCoverage(map) {
    fillKv('coverage', [
      ['Known voxels', count(map.known_voxels)],
      ['Occupied voxels', count(map.occupied_voxels)],
      ['Free voxels', count(map.free_voxels)],
      ['Observed', percent(map.observed_fraction, 1)],
    ]);
    const bar = $('coverage-bar');
    if (bar) {
      const f = isNum(map.observed_fraction) ? Math.min(1, Math.max(0, map.observed_fraction)) : 0;
      bar.value = f;
      bar.title = percent(map.observed_fraction, 1) + ' of the volume observed';
    }
  }

  function renderMemory(mem) {
    const after = mem.heap_allocations_after_seal;
    const e = $('heap-after-seal');
    if (e) {
      // The back end's OctoMap and FCL allocate after the seal by design (docs/mission-outputs.md):
      // shown, not flagged.
      e.textContent = '(heap allocations after seal: ' + count(after) + ')';
    }
    const lines = arr(mem.lines);
    if (lines.length === 0) {
      fillTable('memory', [emptyRow(7, 'no memory lines')]);
      return;
    }
    fillTable('memory', lines.map((raw) => {
      const l = obj(raw);
      const fill = isNum(l.used) && isNum(l.capacity) && l.capacity > 0 ? l.used / l.capacity : null;
      // A plan line is carved to its computed size, so a full one is normal: a neutral bar.
      const g = bar(l.used, l.capacity, percent(fill, 1) + ' used, high-water ' + bytes(l.high_water));
      const wrap = el('span', null, 'gauge');
      wrap.append(g, el('span', percent(fill, 0), 'pct'));
      return tr([
        str(l.name),
        bytes(l.used),
        bytes(l.high_water),
        bytes(l.capacity),
        wrap,
        {text: count(l.refused), cls: l.refused > 0 ? 'warn' : ''},
        l.heap === true ? 'heap' : 'plan',
      ]);
    }));
  }

  function renderQueues(queues) {
    if (queues.length === 0) {
      fillTable('queues', [emptyRow(5, 'no queues')]);
      return;
    }
    fillTable('queues', queues.map((raw) => {
      const q = obj(raw);
      const wrap = el('span', null, 'gauge');
      wrap.append(gauge(q.depth, q.capacity, count(q.depth) + ' of ' + count(q.capacity)));
      return tr([
        str(q.name),
        count(q.depth) + ' / ' + count(q.capacity),
        wrap,
        count(q.high_water),
        {text: count(q.dropped), cls: q.dropped > 0 ? 'warn' : ''},
      ]);
    }));
  }

  // Sensor faults as the mission sees them: one under way is marked.
  function renderFaults(faults) {
    if (faults.length === 0) {
      fillTable('faults', [emptyRow(4, 'no sensor data yet')]);
      return;
    }
    fillTable('faults', faults.map((raw) => {
      const f = obj(raw);
      const active = f.active === true;
      return tr([
        {text: str(f.name), cls: active ? 'warn' : ''},
        {text: active ? 'active' : 'no', cls: active ? 'warn' : ''},
        count(f.count),
        fixed(f.seconds, 1),
      ]);
    }));
  }

  // The mission's fixed capacities: a full one (something was refused for it, its rule
  // applied) is marked, with what the mission does about it.
  function renderCapacities(capacities) {
    if (capacities.length === 0) {
      fillTable('capacities', [emptyRow(6, 'no capacities yet')]);
      return;
    }
    fillTable('capacities', capacities.map((raw) => {
      const c = obj(raw);
      const wrap = el('span', null, 'gauge');
      wrap.append(gauge(c.used, c.capacity, count(c.used) + ' of ' + count(c.capacity)));
      return tr([
        str(c.name),
        count(c.used) + ' / ' + count(c.capacity),
        wrap,
        {text: count(c.high_water), cls: c.full === true ? 'warn' : ''},
        {text: count(c.refused), cls: c.refused > 0 ? 'warn' : ''},
        {text: str(c.rule), cls: c.full === true ? 'warn' : ''},
      ]);
    }));
  }

  function renderStages(stages) {
    if (stages.length === 0) {
      fillTable('stages', [emptyRow(5, 'no stage has run yet')]);
      return;
    }
    fillTable('stages', stages.map((raw) => {
      const s = obj(raw);
      return tr([str(s.name), fixed(s.last_ms, 2), fixed(s.mean_ms, 2), fixed(s.max_ms, 2), count(s.runs)]);
    }));
  }

  function renderSensors(sensors) {
    if (sensors.length === 0) {
      fillTable('sensors', [emptyRow(5, 'no sensor streams')]);
      return;
    }
    fillTable('sensors', sensors.map((raw) => {
      const s = obj(raw);
      const stale = isNum(s.age_s) && s.age_s > STALE_SENSOR_S;
      const age = isNum(s.age_s) ? s.age_s.toFixed(1) + ' s' + (stale ? ' (stale)' : '') : 'none yet';
      return tr([
        str(s.name),
        {text: age, cls: stale ? 'stale' : (isNum(s.age_s) ? '' : 'muted')},
        count(s.accepted),
        {text: count(s.missed), cls: s.missed > 0 ? 'warn' : ''},
        {text: byReason(s.rejected), cls: sumReasons(s.rejected) > 0 ? 'reasons warn' : 'reasons'},
      ]);
    }));
  }

  // ---- charts ---------------------------------------------------------------------------------

  function chartsAvailable() {
    return typeof window.Chart === 'function';
  }

  function noCharts() {
    for (const id of ['ur-chart', 'map-chart']) {
      const c = $(id);
      if (c && !c.dataset.missing) {
        c.dataset.missing = '1';
        c.parentNode.append(el('p', 'Charts unavailable: chart.js did not load.', 'warn'));
      }
    }
  }

  /** Labels 1, 2 and 5 times a power of ten on the log axis, the other ticks stay unlabelled. */
  function logTick(value) {
    if (!(value > 0)) return '';
    const exp = Math.floor(Math.log10(value) + 1e-9);
    const mantissa = Math.round(value / Math.pow(10, exp));
    if (mantissa !== 1 && mantissa !== 2 && mantissa !== 5) return '';
    if (exp >= -3 && exp <= 3) return String(Number(value.toPrecision(1)));
    return mantissa + 'e' + exp;
  }

  function makeUrChart() {
    const canvas = $('ur-chart');
    if (!canvas) return null;
    return new window.Chart(canvas, {
      type: 'line',
      data: {
        datasets: [
          {label: 'U_r', data: [], borderColor: '#1f5fa8', backgroundColor: '#1f5fa8', borderWidth: 2,
           pointRadius: 2, spanGaps: false, order: 1},
          {label: 'U_r = 1 (revisit threshold)', data: [], borderColor: '#b03a2e', backgroundColor: '#b03a2e',
           borderDash: [6, 4], borderWidth: 1.5, pointRadius: 0, pointHoverRadius: 0, order: 3},
          {label: 'loop closure', data: [], showLine: false, pointStyle: 'triangle', pointRadius: 6,
           pointHoverRadius: 7, borderColor: '#1e7b45', backgroundColor: '#2e9e5b', order: 0},
          {label: 'revisit decision', data: [], showLine: false, pointStyle: 'rectRot', pointRadius: 6,
           pointHoverRadius: 7, borderColor: '#a85a00', backgroundColor: '#e08a1e', order: 0},
        ],
      },
      options: {
        animation: false,
        responsive: true,
        maintainAspectRatio: false,
        interaction: {mode: 'nearest', intersect: false},
        scales: {
          x: {type: 'linear', title: {display: true, text: 'submap'}, ticks: {precision: 0}},
          y: {type: 'logarithmic', title: {display: true, text: 'U_r (log)'}, ticks: {callback: logTick}},
        },
        plugins: {
          legend: {labels: {usePointStyle: true, boxHeight: 8, sort: (a, b) => a.datasetIndex - b.datasetIndex}},
          tooltip: {
            callbacks: {
              label: (ctx) => ctx.dataset.label + ': ' + (isNum(ctx.parsed.y) ? ctx.parsed.y.toFixed(3) : DASH) +
                  ' at submap ' + ctx.parsed.x,
            },
          },
        },
      },
    });
  }

  function updateUrChart(chart, h) {
    const subs = arr(h.submaps).map(obj);
    const positive = (v) => (isNum(v) && v > 0 ? v : null);
    let floor = Infinity;
    for (const p of subs) if (positive(p.u_r) !== null) floor = Math.min(floor, p.u_r);
    floor = Number.isFinite(floor) ? Math.min(floor, 1) / 2 : 0.01;
    // One point per kept submap, null where U_r cannot be drawn on a log axis.
    const ur = subs.map((p, i) => ({x: isNum(p.submap) ? p.submap : i, y: positive(p.u_r)}));
    const xs = ur.map((p) => p.x);
    const x0 = xs.length ? Math.min(...xs) : 0;
    const x1 = xs.length ? Math.max(...xs) : 1;
    const marker = (p, i) => ({x: ur[i].x, y: ur[i].y === null ? floor : ur[i].y});
    let top = 1;
    for (const p of ur) if (p.y !== null && p.y > top) top = p.y;
    chart.options.scales.y.suggestedMax = 2 * top;  // Room above the threshold line.
    const ds = chart.data.datasets;
    ds[0].data = ur;
    ds[1].data = [{x: x0, y: 1}, {x: x1 > x0 ? x1 : x0 + 1, y: 1}];
    ds[2].data = subs.map(marker).filter((_, i) => subs[i].loop_closures > 0);
    ds[3].data = subs.map(marker).filter((_, i) => subs[i].mode === 'revisit');
    chart.update('none');
  }

  function prepareCells(map) {
    const nx = isNum(map.nx) ? map.nx : 0;
    const ny = isNum(map.ny) ? map.ny : 0;
    const occ = arr(map.occupied);
    const cell = isNum(map.cell_m) && map.cell_m > 0 ? map.cell_m : 0;
    const x0 = isNum(map.min_x_m) ? map.min_x_m : 0;
    const y0 = isNum(map.min_y_m) ? map.min_y_m : 0;
    const cells = [];
    let max = 1;
    if (cell > 0) {
      for (let iy = 0; iy < ny; ++iy) {
        for (let ix = 0; ix < nx; ++ix) {
          const c = occ[iy * nx + ix];
          if (isNum(c) && c > 0) {
            cells.push({x: x0 + (ix + 0.5) * cell, y: y0 + (iy + 0.5) * cell, c: c});
            if (c > max) max = c;
          }
        }
      }
    }
    state.cells = cells;
    state.cellMax = max;
    state.cellM = cell;
    state.mapVersionDrawn = -1;
  }

  function cellShade(ctx) {
    const raw = ctx.raw;
    const t = raw && isNum(raw.c) ? Math.min(1, raw.c / state.cellMax) : 0.5;
    const g = Math.round(200 - 150 * t);
    return 'rgb(' + g + ',' + g + ',' + g + ')';
  }

  function cellRadius(ctx) {
    const sx = ctx.chart.scales.x;
    if (!sx || !(state.cellM > 0)) return 2;
    const half = Math.abs(sx.getPixelForValue(state.cellM) - sx.getPixelForValue(0)) / 2;
    // pointStyle 'rect' draws a square of side radius·√2.
    return Math.max(1, half * Math.SQRT2);
  }

  function makeMapChart() {
    const canvas = $('map-chart');
    if (!canvas) return null;
    return new window.Chart(canvas, {
      type: 'scatter',
      data: {
        datasets: [
          {label: 'occupied', data: [], pointStyle: 'rect', pointRadius: cellRadius, pointHoverRadius: cellRadius,
           backgroundColor: cellShade, borderWidth: 0, hoverBorderWidth: 0, order: 10},
          {label: 'estimated', data: [], showLine: true, borderColor: '#1f5fa8', backgroundColor: '#1f5fa8',
           borderWidth: 2, pointRadius: 2, spanGaps: false, order: 3},
          {label: 'dead reckoning', data: [], showLine: true, borderColor: '#8a5a2b', backgroundColor: '#8a5a2b',
           borderDash: [6, 4], borderWidth: 1.5, pointRadius: 0, spanGaps: false, order: 4},
          {label: 'revisit candidates', data: [], pointStyle: 'circle', borderWidth: 2,
           pointRadius: (ctx) => (ctx.raw && ctx.raw.chosen ? 8 : 6),
           borderColor: (ctx) => (ctx.raw && ctx.raw.chosen ? '#b03a2e' : '#d68910'),
           backgroundColor: (ctx) => (ctx.raw && ctx.raw.chosen ? 'rgba(176,58,46,0.75)' : 'rgba(214,137,16,0.15)'),
           order: 1},
          {label: 'latest base pose', data: [], pointStyle: 'crossRot', pointRadius: 7, borderWidth: 2,
           borderColor: '#000', backgroundColor: '#000', order: 0},
        ],
      },
      options: {
        animation: false,
        responsive: true,
        maintainAspectRatio: false,
        scales: {
          x: {type: 'linear', title: {display: true, text: 'x (m)'}, ticks: {includeBounds: false}},
          y: {type: 'linear', title: {display: true, text: 'y (m)'}, ticks: {includeBounds: false}},
        },
        plugins: {
          legend: {labels: {usePointStyle: true, boxHeight: 8, sort: (a, b) => a.datasetIndex - b.datasetIndex}},
          tooltip: {
            callbacks: {
              label: (ctx) => {
                const r = ctx.raw || {};
                const at = '(' + fixed(ctx.parsed.x, 1) + ', ' + fixed(ctx.parsed.y, 1) + ') m';
                if (ctx.datasetIndex === 0) return 'occupied ' + count(r.c) + ' voxels at ' + at;
                if (isNum(r.submap)) {
                  return ctx.dataset.label + ': submap ' + r.submap + (r.chosen ? ' (chosen)' : '') + ' at ' + at;
                }
                return ctx.dataset.label + ' at ' + at;
              },
            },
          },
        },
      },
    });
  }

  function poseXY(p, submap) {
    const o = obj(p);
    return isNum(o.x_m) && isNum(o.y_m) ? {x: o.x_m, y: o.y_m, submap: submap} : {x: null, y: null, submap: submap};
  }

  function updateMapChart(chart, s, h, map) {
    const subs = arr(h && h.submaps).map(obj);
    const ds = chart.data.datasets;
    const mapVersion = map && isNum(map.version) ? map.version : -2;
    if (state.mapVersionDrawn !== mapVersion) {
      ds[0].data = state.cells;
      state.mapVersionDrawn = mapVersion;
    }
    ds[1].data = subs.map((p) => poseXY(p.estimated, p.submap));
    ds[2].data = subs.map((p) => poseXY(p.dead_reckoned, p.submap));
    const bySubmap = new Map();
    for (const p of subs) if (isNum(p.submap)) bySubmap.set(p.submap, p);
    const cands = arr(obj(s && s.decision).candidates).map(obj);
    const marks = [];
    for (const c of cands) {
      const p = bySubmap.get(c.submap);
      if (!p) continue;
      const xy = poseXY(p.estimated, c.submap);
      if (xy.x === null) continue;
      xy.chosen = c.chosen === true;
      marks.push(xy);
    }
    ds[3].data = marks;
    const lastPose = subs.length ? poseXY(subs[subs.length - 1].estimated, subs[subs.length - 1].submap) : null;
    ds[4].data = lastPose && lastPose.x !== null ? [lastPose] : [];

    // Equal-ish aspect: the same metres per pixel along x and y, around everything drawn.
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    const grow = (x, y) => {
      if (!isNum(x) || !isNum(y)) return;
      x0 = Math.min(x0, x); x1 = Math.max(x1, x);
      y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    };
    if (map && state.cellM > 0 && isNum(map.min_x_m) && isNum(map.min_y_m) && map.nx > 0 && map.ny > 0) {
      grow(map.min_x_m, map.min_y_m);
      grow(map.min_x_m + map.nx * state.cellM, map.min_y_m + map.ny * state.cellM);
    }
    for (const d of [ds[1].data, ds[2].data]) for (const p of d) grow(p.x, p.y);
    const sx = chart.options.scales.x;
    const sy = chart.options.scales.y;
    if (Number.isFinite(x0)) {
      const area = chart.chartArea;
      const ratio = area && area.height > 0 ? (area.right - area.left) / (area.bottom - area.top) : 1;
      let w = Math.max(x1 - x0, 1) * 1.06;
      let hgt = Math.max(y1 - y0, 1) * 1.06;
      if (w / hgt < ratio) w = hgt * ratio; else hgt = w / ratio;
      const cx = (x0 + x1) / 2;
      const cy = (y0 + y1) / 2;
      sx.min = cx - w / 2; sx.max = cx + w / 2;
      sy.min = cy - hgt / 2; sy.max = cy + hgt / 2;
    } else {
      delete sx.min; delete sx.max; delete sy.min; delete sy.max;
    }
    chart.update('none');
  }

  function renderCharts() {
    if (!chartsAvailable()) {
      noCharts();
      return;
    }
    if (!state.urChart) state.urChart = makeUrChart();
    if (!state.mapChart) state.mapChart = makeMapChart();
    if (state.urChart && state.history) updateUrChart(state.urChart, state.history);
    if (state.mapChart && (state.history || state.map)) {
      updateMapChart(state.mapChart, state.status, state.history, state.map);
    }
  }

  function start() {
    renderConnection();
    setInterval(renderConnection, 1000);
    pollStatus();
    pollMap();
  }

  if (document.readyState === 'loading') {
    document.addEventListener('DOMContentLoaded', start);
  } else {
    start();
  }
})();
