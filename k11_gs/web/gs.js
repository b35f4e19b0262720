// K11 ground station page: one WebSocket for the state (pushed by the node at its own
// wall-clock rate) and manual drive; HTTP POSTs for the other controls. Plain canvas
// charts, no library, nothing fetched from outside.
'use strict';
(function () {
  const token = new URLSearchParams(location.search).get('token') || '';
  const $ = (id) => document.getElementById(id);
  const WHEEL_COLORS = ['#2563eb', '#16a34a', '#dc2626', '#9333ea'];
  let control = false;
  let ws = null;
  let last = null;
  let catalogueModes = [];
  let driveLimits = {max_speed_m_s: 0.3, max_turn_rad_s: 0.5};
  const held = new Set();
  const HEAVY = ['true_path', 'est_path', 'battery_series', 'motor_series', 'rul_series'];
  const histories = {true_path: [], est_path: [], battery_series: [], motor_series: [],
    rul_series: {}};
  let driveTimer = null;

  const fmt = (v, digits = 2, unit = '') =>
    (v === null || v === undefined || Number.isNaN(v)) ? '–' : v.toFixed(digits) + unit;
  const esc = (s) => String(s).replace(/[&<>"]/g,
    (c) => ({'&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;'}[c]));

  function message(text, ok) {
    const el = $('control-msg');
    el.textContent = text;
    el.className = 'line ' + (ok ? 'ok' : 'error');
  }

  // -- connection ----------------------------------------------------------------------
  function connect() {
    const proto = location.protocol === 'https:' ? 'wss' : 'ws';
    ws = new WebSocket(`${proto}://${location.host}/ws?token=${encodeURIComponent(token)}`);
    ws.onopen = () => { $('conn').textContent = 'connected'; $('conn').className = 'pill ok'; };
    ws.onclose = () => {
      $('conn').textContent = 'disconnected: retrying';
      $('conn').className = 'pill bad';
      stopDrive();
      setTimeout(connect, 1000);
    };
    ws.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      if (msg.type === 'hello') {
        control = msg.control;
        setControl(control);
      } else if (msg.type === 'state') {
        // The histories come once a second (heavy); in between, the last ones are kept.
        for (const key of HEAVY) {
          if (msg.heavy) histories[key] = msg[key]; else msg[key] = histories[key];
        }
        last = msg;
        window.k11StatesSeen = (window.k11StatesSeen || 0) + 1;   // read by the tests
        render(msg);
      } else if (msg.type === 'error') {
        message(msg.message, false);
      }
    };
  }

  function setControl(on) {
    $('mode').textContent = on ? 'control' : 'read-only';
    $('mode').className = 'pill ' + (on ? 'ok' : '');
    $('readonly-note').hidden = on;
    for (const id of ['fault-controls', 'drive-controls']) $(id).disabled = !on;
    $('sim-controls').disabled = !on || !last || last.paused === null;
  }

  // -- rendering -----------------------------------------------------------------------
  function render(s) {
    $('source').textContent = 'source: ' + s.source + (s.source_detail ? ` (${s.source_detail})` : '');
    $('simtime').textContent = 't = ' + fmt(s.t_s, 1, ' s');
    $('rate').textContent = s.rate === null ? 'rate –' : `rate ${fmt(s.rate, 1)}x real time`;
    const stale = Object.entries(s.stale || {}).filter(([, age]) => age !== null);
    $('stale').hidden = stale.length === 0;
    $('stale').textContent = 'STALE: ' + stale.map(([k, age]) => `${k} ${age} s`).join(', ');
    $('paused-pill').hidden = s.paused !== true;
    $('pause-btn').textContent = s.paused ? 'Resume' : 'Pause';
    $('pause-note').textContent = s.paused === null ? 'the simulator offers no pause here' : '';
    $('sim-controls').disabled = !control || s.paused === null;
    $('fault-controls').disabled = !control || !s.injection_allowed;
    $('fault-range').title = s.injection_allowed ? '' : 'no /k11/inject_fault server in this graph';
    const m = s.manual || {};
    $('manual-state').textContent = m.active
      ? `MANUAL: v ${fmt(m.v_m_s, 2)} m/s, turn ${fmt(m.omega_rad_s, 2)} rad/s`
      : 'controller in charge';
    renderMap(s);
    renderBattery(s);
    renderMotors(s);
    renderDiagnoses(s);
    renderPrognosis(s);
    renderPlans(s);
    renderEvents(s);
  }

  function renderMap(s) {
    const c = $('map');
    const g = c.getContext('2d');
    g.clearRect(0, 0, c.width, c.height);
    const pts = [];
    for (const w of s.goals) pts.push([w.x_m, w.y_m]);
    for (const p of s.true_path) pts.push([p[1], p[2]]);
    for (const p of s.est_path) pts.push([p[1], p[2]]);
    if (s.truth && s.truth.x_m !== null && s.truth.x_m !== undefined) pts.push([s.truth.x_m, s.truth.y_m]);
    pts.push([0, 0]);
    let [x0, x1, y0, y1] = [Infinity, -Infinity, Infinity, -Infinity];
    for (const [x, y] of pts) {
      if (x === null || y === null) continue;
      x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    }
    const span = Math.max(x1 - x0, y1 - y0, 10) * 1.1;
    const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    const k = Math.min(c.width, c.height) / span;
    const X = (x) => c.width / 2 + (x - cx) * k;
    const Y = (y) => c.height / 2 - (y - cy) * k;
    const byId = new Map(s.goals.map((w) => [w.id, w]));
    if (s.plan) {   // the plan in force, from the rover's position
      g.setLineDash([6, 4]); g.strokeStyle = '#f59e0b'; g.lineWidth = 1.5; g.beginPath();
      const here = s.estimate && s.estimate.x_m !== undefined ? s.estimate : {x_m: 0, y_m: 0};
      g.moveTo(X(here.x_m), Y(here.y_m));
      const reached = new Set((s.progress && s.progress.reached_ids) || []);
      for (const id of s.plan.ids) {
        const w = byId.get(id);
        if (w && !reached.has(id)) g.lineTo(X(w.x_m), Y(w.y_m));
      }
      g.stroke(); g.setLineDash([]);
    }
    const path = (series, color, width) => {
      if (!series.length) return;
      g.strokeStyle = color; g.lineWidth = width; g.beginPath();
      series.forEach((p, i) => (i ? g.lineTo(X(p[1]), Y(p[2])) : g.moveTo(X(p[1]), Y(p[2]))));
      g.stroke();
    };
    path(s.true_path, '#9ca3af', 3);
    path(s.est_path, '#2563eb', 1.5);
    g.font = '11px sans-serif';
    for (const w of s.goals) {
      g.fillStyle = w.reached ? '#16a34a' : (w.dropped ? '#9ca3af' : '#dc2626');
      g.beginPath(); g.arc(X(w.x_m), Y(w.y_m), 5, 0, 2 * Math.PI); g.fill();
      g.fillStyle = '#111';
      g.fillText(`w${w.id} (${w.reward})${w.dropped ? ' dropped' : ''}`, X(w.x_m) + 7, Y(w.y_m) - 4);
    }
    g.fillStyle = '#111'; g.fillRect(X(0) - 4, Y(0) - 4, 8, 8);
    const t = s.truth || {};
    if (t.x_m !== undefined && t.x_m !== null) {
      g.fillStyle = '#111'; g.beginPath();
      const a = t.theta_rad || 0;
      g.moveTo(X(t.x_m) + 9 * Math.cos(a), Y(t.y_m) - 9 * Math.sin(a));
      g.lineTo(X(t.x_m) + 5 * Math.cos(a + 2.4), Y(t.y_m) - 5 * Math.sin(a + 2.4));
      g.lineTo(X(t.x_m) + 5 * Math.cos(a - 2.4), Y(t.y_m) - 5 * Math.sin(a - 2.4));
      g.fill();
    }
    const p = s.progress || {};
    const pos = t.x_m !== undefined ? `true (${fmt(t.x_m, 1)}, ${fmt(t.y_m, 1)}) m` : '';
    const est = s.estimate && s.estimate.x_m !== undefined
      ? `, estimate (${fmt(s.estimate.x_m, 1)}, ${fmt(s.estimate.y_m, 1)}) m` : '';
    $('progress').textContent = `${p.state || 'no progress yet'}` +
      (p.current_id !== undefined && p.current_id >= 0 ? ` to w${p.current_id}` : '') +
      (p.reward !== undefined ? `, reward ${p.reward}` : '') + (pos ? ` — ${pos}${est}` : '');
  }

  function chart(canvas, series, columns, colors, opts = {}) {
    const g = canvas.getContext('2d');
    g.clearRect(0, 0, canvas.width, canvas.height);
    if (!series.length) return;
    const L = 42, R = 6, T = 6, B = 16;
    const t0 = series[0][0], t1 = Math.max(series[series.length - 1][0], t0 + 1);
    let lo = Infinity, hi = -Infinity;
    for (const p of series) for (const c of columns) {
      const v = p[c];
      if (v !== null && v !== undefined && Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    }
    if (opts.limit !== undefined) { lo = Math.min(lo, opts.limit); hi = Math.max(hi, opts.limit); }
    if (!Number.isFinite(lo)) return;
    if (hi - lo < 1e-6) { hi += 0.5; lo -= 0.5; }
    const X = (t) => L + (t - t0) / (t1 - t0) * (canvas.width - L - R);
    const Y = (v) => T + (hi - v) / (hi - lo) * (canvas.height - T - B);
    g.strokeStyle = '#ccc'; g.strokeRect(L, T, canvas.width - L - R, canvas.height - T - B);
    g.fillStyle = '#555'; g.font = '10px sans-serif';
    g.fillText(hi.toPrecision(4), 2, T + 8); g.fillText(lo.toPrecision(4), 2, canvas.height - B);
    g.fillText(`${t0.toFixed(0)} s`, L, canvas.height - 3);
    g.fillText(`${t1.toFixed(0)} s`, canvas.width - R - 40, canvas.height - 3);
    if (opts.limit !== undefined) {
      g.strokeStyle = '#dc2626'; g.setLineDash([4, 3]); g.beginPath();
      g.moveTo(L, Y(opts.limit)); g.lineTo(canvas.width - R, Y(opts.limit)); g.stroke(); g.setLineDash([]);
    }
    columns.forEach((c, i) => {
      g.strokeStyle = colors[i % colors.length]; g.lineWidth = 1.3; g.beginPath();
      let started = false;
      for (const p of series) {
        const v = p[c];
        if (v === null || v === undefined) { started = false; continue; }
        if (started) g.lineTo(X(p[0]), Y(v)); else { g.moveTo(X(p[0]), Y(v)); started = true; }
      }
      g.stroke();
    });
  }

  function renderBattery(s) {
    const sn = s.sensors || {}, tr = s.truth || {};
    const sv = sn.string_voltage_v || [null, null], soc = tr.string_soc || [null, null];
    const sc = tr.string_current_a || [null, null];
    const pct = (v) => (v === null || v === undefined) ? '–' : (100 * v).toFixed(1) + ' %';
    $('battery').innerHTML =
      `<tr><th></th><th>string A</th><th>string B</th></tr>` +
      `<tr><td>SOC (truth)</td><td class="num">${pct(soc[0])}</td><td class="num">${pct(soc[1])}</td></tr>` +
      `<tr><td>voltage</td><td class="num">${fmt(sv[0], 2, ' V')}</td><td class="num">${fmt(sv[1], 2, ' V')}</td></tr>` +
      `<tr><td>current (truth)</td><td class="num">${fmt(sc[0], 2, ' A')}</td><td class="num">${fmt(sc[1], 2, ' A')}</td></tr>` +
      `<tr><td>bus current</td><td class="num" colspan="2">${fmt(sn.bus_current_a, 3, ' A')}</td></tr>` +
      `<tr><td>cell spread</td><td class="num" colspan="2">${fmt(sn.cell_spread_v === null ? null : 1000 * sn.cell_spread_v, 1, ' mV')} (min ${fmt(sn.cell_min_v, 3, ' V')})</td></tr>`;
    chart($('battery-chart'), s.battery_series, [1, 2], ['#2563eb', '#16a34a']);
  }

  function renderMotors(s) {
    const sn = s.sensors || {}, tr = s.truth || {};
    const limit = s.limits.winding_temp_degc;
    const cur = sn.motor_current_a || [], temp = sn.motor_temperature_degc || [];
    const wind = tr.winding_temp_degc || [], cmd = sn.wheel_cmd_rad_s || [], spd = sn.wheel_speed_rad_s || [];
    let html = '<tr><th>wheel</th><th>current</th><th>speed / cmd</th><th>temp</th><th>winding vs limit</th></tr>';
    s.wheels.forEach((w, i) => {
      const wt = wind[i] !== undefined && wind[i] !== null ? wind[i] : temp[i];
      const frac = wt === null || wt === undefined ? 0 : Math.max(0, Math.min(1, wt / limit));
      html += `<tr><td style="color:${WHEEL_COLORS[i]}">${w}</td><td class="num">${fmt(cur[i], 2, ' A')}</td>` +
        `<td class="num">${fmt(spd[i], 2)} / ${fmt(cmd[i], 2)} rad/s</td><td class="num">${fmt(temp[i], 1, ' °C')}</td>` +
        `<td><div class="bar"><i class="${frac > 0.9 ? 'hot' : ''}" style="width:${(100 * frac).toFixed(0)}%"></i></div>` +
        `${fmt(wt, 1)} / ${limit} °C</td></tr>`;
    });
    $('motors').innerHTML = html;
    chart($('motor-chart'), s.motor_series, [1, 2, 3, 4], WHEEL_COLORS, {limit});
  }

  function renderDiagnoses(s) {
    if (!s.diagnoses.length) return;
    let html = '';
    for (const d of s.diagnoses) {
      html += `<div class="dx" data-diagnoser="${esc(d.diagnoser)}"><b>${esc(d.diagnoser)}</b>: ` +
        `<span class="status status-${esc(d.status)}">${esc(d.status)}</span>` +
        (d.detection_time_s !== null ? ` detected at ${fmt(d.detection_time_s, 2)} s` : '') +
        (d.isolation_time_s !== null ? `, isolated at ${fmt(d.isolation_time_s, 2)} s` : '') +
        ` (${d.n_candidates} candidates)`;
      if (d.candidates.length) {
        html += '<table class="grid"><tr><th>candidate</th><th>weight</th><th>magnitude</th></tr>';
        for (const c of d.candidates.slice(0, 6)) {
          html += `<tr><td>${esc(c.fault_id)}</td><td class="num">${fmt(c.weight, 3)}</td>` +
            `<td class="num">${c.magnitude === null ? '–' : c.magnitude.toPrecision(4)}` +
            `${c.magnitude_std === null ? '' : ' ± ' + c.magnitude_std.toPrecision(2)}</td></tr>`;
        }
        html += '</table>';
      }
      html += '</div>';
    }
    $('diagnoses').innerHTML = html;
  }

  function renderPrognosis(s) {
    const p = s.prognosis;
    if (!p || !p.events) return;
    let html = `<div>${esc(p.prognoser)} at ${fmt(p.t_s, 1)} s, plan ${p.plan_id}, horizon ${fmt(p.horizon_s, 0)} s</div>` +
      '<table class="grid"><tr><th>event</th><th>RUL p5</th><th>p50</th><th>p95</th><th>P(within)</th></tr>';
    for (const e of p.events) {
      html += `<tr><td>${esc(e.event)}</td><td class="num">${fmt(e.rul_p05_s, 0)}</td>` +
        `<td class="num">${e.rul_p50_s === null ? '&gt; horizon' : fmt(e.rul_p50_s, 0)}</td><td class="num">${fmt(e.rul_p95_s, 0)}</td>` +
        `<td class="num">${fmt(e.probability, 2)}</td></tr>`;
    }
    $('prognosis').innerHTML = html + '</table>';
    const eod = s.rul_series.battery_eod || Object.values(s.rul_series)[0] || [];
    chart($('rul-chart'), eod, [1, 2, 3], ['#93c5fd', '#1d4ed8', '#93c5fd']);
  }

  function renderPlans(s) {
    if (!s.plans.length) return;
    let html = '<table class="grid"><tr><th>plan</th><th>at</th><th>by / why</th><th>order</th><th>reward</th><th>energy</th></tr>';
    for (const p of s.plans.slice().reverse()) {
      const current = s.plan && p.plan_id === s.plan.plan_id;
      html += `<tr class="${current ? 'plan-current' : ''}"><td>${p.plan_id}</td><td class="num">${fmt(p.t_s, 1)} s</td>` +
        `<td>${esc(p.planner)}</td><td>[${p.ids.join(', ')}]</td><td class="num">${fmt(p.predicted_reward, 0)}</td>` +
        `<td class="num">${fmt(p.predicted_energy_wh, 1, ' Wh')}</td></tr>`;
    }
    $('plans').innerHTML = html + '</table>';
  }

  const KIND_COLORS = {fault: '#dc2626', diagnosis: '#b45309', plan: '#2563eb',
    waypoint: '#16a34a', control: '#6b7280'};
  function renderEvents(s) {
    const list = $('events');
    const items = s.events.slice(-80).reverse();
    list.innerHTML = items.map((e) =>
      `<li data-kind="${esc(e.kind)}"><span style="color:${KIND_COLORS[e.kind] || '#111'}">` +
      `${fmt(e.t_s, 2)} s</span> ${esc(e.text)}</li>`).join('');
    const c = $('timeline'), g = c.getContext('2d');
    g.clearRect(0, 0, c.width, c.height);
    const kinds = Object.keys(KIND_COLORS);
    const tEnd = Math.max(s.t_s || 1, 1);
    g.font = '11px sans-serif';
    kinds.forEach((k, row) => {
      const y = 12 + row * 20;
      g.fillStyle = '#555'; g.fillText(k, 2, y + 4);
      g.strokeStyle = '#eee'; g.beginPath(); g.moveTo(70, y); g.lineTo(c.width - 4, y); g.stroke();
      g.fillStyle = KIND_COLORS[k];
      for (const e of s.events) {
        if (e.kind !== k || e.t_s === null) continue;
        g.fillRect(70 + (e.t_s / tEnd) * (c.width - 80) - 1.5, y - 6, 3, 12);
      }
    });
  }

  // -- controls ------------------------------------------------------------------------
  async function post(path, body) {
    try {
      const r = await fetch(path, {method: 'POST', headers: {'Content-Type': 'application/json',
        'X-K11-Token': token}, body: JSON.stringify(body)});
      const answer = await r.json();
      message(answer.message, answer.ok);
    } catch (err) {
      message(`${path}: ${err}`, false);
    }
  }

  function modeOf(id) {
    return catalogueModes.find((m) => m.ids.includes(id));
  }

  async function loadCatalogue() {
    const r = await fetch('/api/catalogue');
    const data = await r.json();
    catalogueModes = data.modes;
    driveLimits = data.drive;
    const sel = $('fault-id');
    for (const m of catalogueModes) {
      const group = document.createElement('optgroup');
      group.label = m.mode;
      for (const id of m.ids) {
        const o = document.createElement('option');
        o.value = id; o.textContent = id; group.appendChild(o);
      }
      sel.appendChild(group);
    }
    sel.value = 'parasitic_load';
    showRange();
  }

  function showRange() {
    const m = modeOf($('fault-id').value);
    if (!m) return;
    $('magnitude').disabled = !m.has_magnitude;
    $('fault-range').textContent = m.has_magnitude
      ? `${m.unit || 'no unit'}; typical ${m.typical_range.join('–')}, allowed ${m.allowed_range.map((v) => v === null ? '∞' : v).join('–')}`
      : 'no magnitude';
  }

  function driveCommand() {
    let v = 0, w = 0;
    if (held.has('up')) v += driveLimits.max_speed_m_s;
    if (held.has('down')) v -= driveLimits.max_speed_m_s;
    if (held.has('left')) w += driveLimits.max_turn_rad_s;
    if (held.has('right')) w -= driveLimits.max_turn_rad_s;
    return {type: 'hold', v_m_s: v, omega_rad_s: w};
  }

  function sendHold() {
    if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(driveCommand()));
  }

  function press(dir) {
    if (!control) { message('manual drive refused: read-only page (no session token)', false); }
    if (held.has(dir)) return;
    held.add(dir);
    document.querySelector(`[data-drive="${dir}"]`).classList.add('held');
    sendHold();
    if (!driveTimer) driveTimer = setInterval(sendHold, 100);
  }

  function lift(dir) {
    if (!held.delete(dir)) return;
    document.querySelector(`[data-drive="${dir}"]`).classList.remove('held');
    if (held.size === 0) stopDrive(); else sendHold();
  }

  function stopDrive() {
    held.clear();
    document.querySelectorAll('.pad button').forEach((b) => b.classList.remove('held'));
    if (driveTimer) { clearInterval(driveTimer); driveTimer = null; }
    if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify({type: 'release'}));
  }

  const KEYS = {ArrowUp: 'up', ArrowDown: 'down', ArrowLeft: 'left', ArrowRight: 'right'};
  window.addEventListener('keydown', (e) => {
    const dir = KEYS[e.key];
    if (!dir || e.target.tagName === 'INPUT' || e.target.tagName === 'SELECT') return;
    e.preventDefault();
    press(dir);
  });
  window.addEventListener('keyup', (e) => { const dir = KEYS[e.key]; if (dir) { e.preventDefault(); lift(dir); } });
  window.addEventListener('blur', stopDrive);
  window.addEventListener('pagehide', stopDrive);
  document.addEventListener('visibilitychange', () => { if (document.hidden) stopDrive(); });
  document.querySelectorAll('.pad button').forEach((b) => {
    const dir = b.dataset.drive;
    b.addEventListener('pointerdown', (e) => { e.preventDefault(); press(dir); });
    for (const ev of ['pointerup', 'pointerleave', 'pointercancel']) b.addEventListener(ev, () => lift(dir));
  });
  $('fault-id').addEventListener('change', showRange);
  $('inject-btn').addEventListener('click', () => {
    const m = modeOf($('fault-id').value);
    const magnitude = m && m.has_magnitude ? Number($('magnitude').value) : 0;
    if (m && m.has_magnitude && $('magnitude').value.trim() === '') {
      message('inject_fault refused: give a magnitude', false); return;
    }
    post('/api/inject', {fault_id: $('fault-id').value, magnitude});
  });
  $('clear-btn').addEventListener('click', () => post('/api/clear', {fault_id: $('fault-id').value}));
  $('clear-all-btn').addEventListener('click', () => post('/api/clear', {fault_id: ''}));
  $('pause-btn').addEventListener('click', () => post('/api/pause', {paused: !(last && last.paused)}));

  loadCatalogue().catch((err) => message(`catalogue: ${err}`, false));
  connect();
}());
