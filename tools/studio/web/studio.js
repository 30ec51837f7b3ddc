// ductus studio page: targets in machine millimetres (y up), the server computes everything
// (docs/studio.md); this file only edits the plan, draws replies and keeps one request in flight.
const $ = (id) => document.getElementById(id);
const SVGNS = 'http://www.w3.org/2000/svg';
const DEFAULT_STROKE = { dt: 0.4, theta: 0.0 };

const state = {
  config: null,
  gestures: [],          // [{targets: [[x, y], …], strokes: [{dt, theta}, …]}] as the user edits them
  active: -1,            // gesture that clicks extend
  selected: null,        // {g, i}: target i of gesture g (stroke i ends there)
  shown: null,           // plan the server last returned (stylised or as sent)
  shownMap: [],          // shown gesture index → user gesture index
  trajectory: null,
  inFlight: false,
  pending: false,
  updates: 0,
  plotTimer: null,
};

async function api(path, body) {
  const res = await fetch(path, body === undefined ? {} : {
    method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body),
  });
  const type = res.headers.get('Content-Type') || '';
  const data = type.startsWith('application/json') ? await res.json() : await res.text();
  if (!res.ok) throw new Error(typeof data === 'object' ? `${data.field ? data.field + ': ' : ''}${data.error}` : data);
  return data;
}

function setStatus(text) { $('status').textContent = text; }

// ---- the plan ---------------------------------------------------------------------------------
function planFromGestures() {
  const gestures = [], map = [];
  state.gestures.forEach((g, gi) => {
    if (g.targets.length < 2) return;
    gestures.push({
      targets: g.targets.map(([x, y]) => [x, y]),
      strokes: g.strokes.map((s) => ({ dt: s.dt, theta: s.theta, T: 0.3, Ac: 0.1 })),
    });
    map.push(gi);
  });
  return { plan: { gestures }, map };
}

function stylising() { return $('model').value !== ''; }

function requestUpdate() {
  if (state.inFlight) { state.pending = true; return; }
  const { plan, map } = planFromGestures();
  if (plan.gestures.length === 0) {
    state.shown = null; state.trajectory = null; drawTrajectory(); drawStrokePanel();
    return;
  }
  state.inFlight = true;
  document.body.dataset.busy = '1';
  const req = stylising()
    ? api('/api/stylise', { plan, model: $('model').value, seed: Number($('seed').value), bias: Number($('bias').value),
                            prime: $('prime').value || null })
    : api('/api/trajectory', { plan }).then((r) => ({ plan, trajectory: r.trajectory }));
  req.then((r) => {
    state.shown = r.plan; state.shownMap = map; state.trajectory = r.trajectory;
    state.updates += 1; document.body.dataset.updates = String(state.updates);
    drawTrajectory(); drawStrokePanel(); scheduleEstimate(); setStatus('');
  }).catch((e) => setStatus(e.message)).finally(() => {
    state.inFlight = false;
    if (state.pending) { state.pending = false; requestUpdate(); } else document.body.dataset.busy = '0';
  });
}

let estimateTimer = null;
function scheduleEstimate() {
  clearTimeout(estimateTimer);
  estimateTimer = setTimeout(async () => {
    if (!state.shown) return;
    try {
      const r = await api('/api/compile', { plan: state.shown });
      $('plot-time').textContent = `${r.estimated_s.toFixed(1)} s`;
      $('compile-message').textContent = '';
    } catch (e) {
      $('plot-time').textContent = '–';
      $('compile-message').textContent = e.message;
    }
  }, 250);
}

// ---- drawing ----------------------------------------------------------------------------------
function el(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function speedColour(v, vmax) {
  const f = vmax > 0 ? Math.min(1, v / vmax) : 0;
  return `hsl(${Math.round(240 * (1 - f))}, 85%, 45%)`;
}

function drawTargets() {
  const polys = $('polygons'), dots = $('targets');
  polys.replaceChildren(); dots.replaceChildren();
  const r = state.config ? Math.max(1.2, 0.008 * (state.config.machine.work_area.max[0] - state.config.machine.work_area.min[0])) : 2;
  state.gestures.forEach((g, gi) => {
    const pts = g.targets.map(([x, y]) => `${x},${-y}`).join(' ');
    el('polyline', { points: pts, class: 'polygon' }, polys);
    if (state.selected && state.selected.g === gi && state.selected.i > 0) {
      const a = g.targets[state.selected.i - 1], b = g.targets[state.selected.i];
      el('line', { x1: a[0], y1: -a[1], x2: b[0], y2: -b[1], class: 'polygon selected' }, polys);
    }
    g.targets.forEach(([x, y], i) => {
      const sel = state.selected && state.selected.g === gi && state.selected.i === i;
      const c = el('circle', { cx: x, cy: -y, r, class: `target${i === 0 ? ' first' : ''}${sel ? ' selected' : ''}`,
                               'data-g': gi, 'data-i': i }, dots);
      c.addEventListener('pointerdown', (ev) => startDrag(ev, gi, i));
    });
  });
  const n = state.gestures.reduce((a, g) => a + g.targets.length, 0);
  $('target-count').textContent = n;
  $('stroke-count').textContent = state.gestures.reduce((a, g) => a + Math.max(0, g.targets.length - 1), 0);
}

function drawTrajectory() {
  const group = $('traj-colour');
  group.replaceChildren();
  const t = state.trajectory;
  if (!t) {
    $('traj-path').setAttribute('d', ''); $('speed-path').setAttribute('d', '');
    $('duration').textContent = '–'; $('peak-speed').textContent = '–'; $('plot-time').textContent = '–';
    return;
  }
  let d = '';
  for (let k = 0; k < t.samples; k++) {
    const newRun = k === 0 || t.segment[k] !== t.segment[k - 1];
    d += `${newRun ? 'M' : 'L'}${t.x[k].toFixed(3)},${(-t.y[k]).toFixed(3)}`;
    if (!newRun) {
      el('line', { x1: t.x[k - 1], y1: -t.y[k - 1], x2: t.x[k], y2: -t.y[k],
                   stroke: speedColour(0.5 * (t.speed[k] + t.speed[k - 1]), t.max_speed) }, group);
    }
  }
  $('traj-path').setAttribute('d', d);
  $('duration').textContent = `${t.duration_s.toFixed(2)} s`;
  $('peak-speed').textContent = `${t.max_speed.toFixed(0)} mm/s`;
  drawSpeed(t);
}

function drawSpeed(t) {
  const W = 600, H = 170, L = 40, B = 20, T = 8;
  const axes = $('speed-axes');
  axes.replaceChildren();
  const t0 = t.start_s, t1 = Math.max(t.end_s, t0 + 1e-3), vmax = Math.max(t.max_speed, 1e-9);
  const X = (s) => L + (W - L - 8) * (s - t0) / (t1 - t0);
  const Y = (v) => H - B - (H - B - T) * v / vmax;
  el('line', { x1: L, y1: H - B, x2: W - 8, y2: H - B, class: 'axis' }, axes);
  el('line', { x1: L, y1: T, x2: L, y2: H - B, class: 'axis' }, axes);
  el('text', { x: 2, y: T + 8, class: 'axis-label' }, axes).textContent = `${vmax.toFixed(0)}`;
  el('text', { x: 2, y: H - B, class: 'axis-label' }, axes).textContent = 'mm/s';
  el('text', { x: L, y: H - 4, class: 'axis-label' }, axes).textContent = `${t0.toFixed(2)} s`;
  el('text', { x: W - 60, y: H - 4, class: 'axis-label' }, axes).textContent = `${t1.toFixed(2)} s`;
  let d = '';
  for (let k = 0; k < t.samples; k++) {
    const newRun = k === 0 || t.segment[k] !== t.segment[k - 1];
    d += `${newRun ? 'M' : 'L'}${X(t.t[k]).toFixed(2)},${Y(t.speed[k]).toFixed(2)}`;
  }
  $('speed-path').setAttribute('d', d);
}

// The selected stroke's Δt and θ: editable without a model; the model's prediction with one.
function drawStrokePanel() {
  const s = state.selected;
  const has = s && s.i > 0 && state.gestures[s.g] && s.i < state.gestures[s.g].targets.length;
  $('stroke-name').textContent = has ? `${s.i} of gesture ${s.g + 1}` : 'none';
  let values = null;
  if (has) {
    values = state.gestures[s.g].strokes[s.i - 1];
    if (stylising() && state.shown) {
      const k = state.shownMap.indexOf(s.g);
      if (k >= 0 && state.shown.gestures[k]) values = state.shown.gestures[k].strokes[s.i - 1];
    }
  }
  for (const id of ['dt', 'theta']) {
    $(id).disabled = !has || stylising();
    if (values) { $(id).value = values[id]; $(`${id}-value`).textContent = Number(values[id]).toFixed(2); }
    else $(`${id}-value`).textContent = '';
  }
}

// ---- editing ----------------------------------------------------------------------------------
function toMM(ev) {
  const svg = $('canvas');
  const p = svg.createSVGPoint();
  p.x = ev.clientX; p.y = ev.clientY;
  const q = p.matrixTransform(svg.getScreenCTM().inverse());
  return [Math.round(q.x * 100) / 100, Math.round(-q.y * 100) / 100];
}

let drag = null;
function startDrag(ev, g, i) {
  ev.stopPropagation(); ev.preventDefault();
  state.selected = { g, i }; state.active = g;
  drag = { g, i, id: ev.pointerId };
  $('canvas').setPointerCapture(ev.pointerId);
  drawTargets(); drawStrokePanel();
}

function onCanvasDown(ev) {
  if (ev.button !== 0) return;
  const p = toMM(ev);
  if (ev.shiftKey || state.active < 0 || !state.gestures[state.active]) {
    state.gestures.push({ targets: [p], strokes: [] });
    state.active = state.gestures.length - 1;
  } else {
    const g = state.gestures[state.active];
    g.targets.push(p);
    g.strokes.push({ ...(g.strokes[g.strokes.length - 1] || DEFAULT_STROKE) });
  }
  state.selected = { g: state.active, i: state.gestures[state.active].targets.length - 1 };
  drawTargets(); drawStrokePanel(); requestUpdate();
}

function onCanvasMove(ev) {
  if (!drag || ev.pointerId !== drag.id) return;
  state.gestures[drag.g].targets[drag.i] = toMM(ev);
  drawTargets(); requestUpdate();
}

function onCanvasUp(ev) {
  if (drag && ev.pointerId === drag.id) { drag = null; requestUpdate(); }
}

function deleteSelected() {
  const s = state.selected;
  if (!s) return;
  const g = state.gestures[s.g];
  g.targets.splice(s.i, 1);
  g.strokes.splice(Math.max(0, s.i - 1), 1);
  if (g.targets.length === 0) { state.gestures.splice(s.g, 1); state.active = state.gestures.length - 1; }
  state.selected = null;
  drawTargets(); drawStrokePanel(); requestUpdate();
}

function onSlider(id) {
  const s = state.selected;
  if (!s || s.i === 0 || stylising()) return;
  state.gestures[s.g].strokes[s.i - 1][id] = Number($(id).value);
  $(`${id}-value`).textContent = Number($(id).value).toFixed(2);
  drawTargets(); requestUpdate();
}

function setGesturesFromPlan(plan) {
  state.gestures = plan.gestures.map((g) => ({
    targets: g.targets.map(([x, y]) => [x, y]),
    strokes: g.strokes.map((s) => ({ dt: s.dt, theta: s.theta })),
  }));
  state.active = state.gestures.length - 1;
  state.selected = null;
}

function download(name, text, type) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(new Blob([text], { type }));
  a.download = name;
  document.body.appendChild(a); a.click(); a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

async function exportAs(kind) {
  if (!state.shown) { setStatus('nothing to export yet: add at least two targets'); return; }
  try {
    if (kind === 'plan') download('studio.plan.json', await api('/api/export/plan', { plan: state.shown }), 'application/json');
    if (kind === 'svg') download('studio.svg', await api('/api/export/svg', { plan: state.shown }), 'image/svg+xml');
    if (kind === 'gcode') download('studio.gcode', (await api('/api/compile', { plan: state.shown })).text, 'text/plain');
  } catch (e) { setStatus(e.message); }
}

// A new tag from the shape and style models, centred on the work area; its generated Δt and θ
// become the user's own (choose a style model again to restylise it).
async function generateTag() {
  try {
    const r = await api('/api/generate', {
      vtp: $('vtp').value, dpp: $('model').value || null, targets: Number($('gen-targets').value),
      seed: Number($('seed').value), bias: Number($('bias').value),
      prime_vtp: Array.from($('prime-vtp').selectedOptions, (o) => o.value), prime_dpp: $('prime').value || null,
    });
    const pts = r.plan.gestures.flatMap((g) => g.targets);
    const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
    const wa = state.config.machine.work_area;
    const dx = (wa.min[0] + wa.max[0]) / 2 - (Math.min(...xs) + Math.max(...xs)) / 2;
    const dy = (wa.min[1] + wa.max[1]) / 2 - (Math.min(...ys) + Math.max(...ys)) / 2;
    for (const g of r.plan.gestures) g.targets = g.targets.map(([x, y]) => [x + dx, y + dy]);
    setGesturesFromPlan(r.plan);
    $('model').value = '';
    $('generate-message').textContent = `generated ${pts.length} targets in ${r.plan.gestures.length} gestures`;
    drawTargets(); drawStrokePanel(); requestUpdate();
  } catch (e) { $('generate-message').textContent = e.message; }
}

// ---- plotting ---------------------------------------------------------------------------------
function showPlot(s) {
  const running = s.state === 'running' || s.state === 'connecting' || s.state === 'paused';
  $('plot').disabled = running;
  $('pause').disabled = !running || s.state === 'paused';
  $('resume').disabled = s.state !== 'paused';
  $('abort').disabled = !running;
  $('plot-progress').value = s.fraction || 0;
  $('plot-state').textContent = `${s.state}${s.total ? ` · ${s.acked}/${s.total} lines` : ''}` +
    `${running && s.eta_s ? ` · ETA ${s.eta_s.toFixed(0)} s` : ''}${s.message ? ` · ${s.message}` : ''}`;
  $('plot-state').dataset.state = s.state;
  if (running && !state.plotTimer) state.plotTimer = setInterval(pollPlot, 250);
  if (!running && state.plotTimer) { clearInterval(state.plotTimer); state.plotTimer = null; }
}

async function pollPlot() {
  try { showPlot(await api('/api/plot/status')); } catch (e) { setStatus(e.message); }
}

async function plotCommand(path, body) {
  try { showPlot(await api(path, body)); } catch (e) { setStatus(e.message); }
}

// ---- start ------------------------------------------------------------------------------------
async function init() {
  const cfg = await api('/api/config');
  state.config = cfg;
  const styles = cfg.models.filter((m) => m.kind !== 'vtp'), shapes = cfg.models.filter((m) => m.kind === 'vtp');
  for (const m of styles) {
    const o = document.createElement('option');
    o.value = m.name; o.textContent = `${m.name} (${m.layers}×${m.hidden})`;
    $('model').appendChild(o);
  }
  if (styles.length > 0) $('model').value = styles[0].name;
  if (shapes.length > 0) $('vtp').innerHTML = '';
  for (const m of shapes) {
    const o = document.createElement('option');
    o.value = m.name; o.textContent = `${m.name} (${m.layers}×${m.hidden})`;
    $('vtp').appendChild(o);
  }
  $('generate').disabled = shapes.length === 0 || styles.length === 0;
  for (const p of cfg.primes) {
    for (const id of ['prime', 'prime-vtp']) {
      const o = document.createElement('option');
      o.value = p; o.textContent = p;
      $(id).appendChild(o);
    }
  }
  const wa = cfg.machine.work_area;
  const w = wa.max[0] - wa.min[0], h = wa.max[1] - wa.min[1], pad = 0.03 * Math.max(w, h);
  $('canvas').setAttribute('viewBox', `${wa.min[0] - pad} ${-wa.max[1] - pad} ${w + 2 * pad} ${h + 2 * pad}`);
  const rect = $('work-area');
  rect.setAttribute('x', wa.min[0]); rect.setAttribute('y', -wa.max[1]);
  rect.setAttribute('width', w); rect.setAttribute('height', h);
  $('machine-name').textContent = `${cfg.machine.name}: ${w.toFixed(0)} × ${h.toFixed(0)} mm`;
  $('port-name').textContent = `→ ${cfg.port}`;

  const canvas = $('canvas');
  canvas.addEventListener('pointerdown', onCanvasDown);
  canvas.addEventListener('pointermove', onCanvasMove);
  canvas.addEventListener('pointerup', onCanvasUp);
  canvas.addEventListener('pointercancel', onCanvasUp);
  document.addEventListener('keydown', (ev) => {
    if ((ev.key === 'Delete' || ev.key === 'Backspace') && ev.target === document.body) deleteSelected();
  });
  for (const id of ['dt', 'theta']) $(id).addEventListener('input', () => onSlider(id));
  for (const id of ['model', 'seed', 'bias', 'prime']) $(id).addEventListener('input', () => { drawStrokePanel(); requestUpdate(); });
  $('apply-style').addEventListener('click', () => {
    if (!state.shown || !stylising()) return;
    state.shown.gestures.forEach((g, k) => {
      const u = state.gestures[state.shownMap[k]];
      if (u) u.strokes = g.strokes.map((s) => ({ dt: s.dt, theta: s.theta }));
    });
    $('model').value = '';
    drawStrokePanel(); requestUpdate();
  });
  $('clear').addEventListener('click', () => {
    state.gestures = []; state.active = -1; state.selected = null;
    drawTargets(); requestUpdate();
  });
  $('file').addEventListener('change', async () => {
    const f = $('file').files[0];
    if (!f) return;
    try {
      const r = await api('/api/load', { name: f.name, text: await f.text() });
      setGesturesFromPlan(r.plan);
      setStatus(`loaded ${f.name} (${r.format}, ${r.strokes} strokes)`);
      drawTargets(); requestUpdate();
    } catch (e) { setStatus(e.message); }
  });
  $('generate').addEventListener('click', generateTag);
  $('export-plan').addEventListener('click', () => exportAs('plan'));
  $('export-svg').addEventListener('click', () => exportAs('svg'));
  $('export-gcode').addEventListener('click', () => exportAs('gcode'));
  $('plot').addEventListener('click', () => {
    if (!state.shown) { setStatus('nothing to plot yet'); return; }
    plotCommand('/api/plot/start', { plan: state.shown });
  });
  $('pause').addEventListener('click', () => plotCommand('/api/plot/pause', {}));
  $('resume').addEventListener('click', () => plotCommand('/api/plot/resume', {}));
  $('abort').addEventListener('click', () => plotCommand('/api/plot/abort', {}));
  drawTargets(); drawStrokePanel(); pollPlot();
  document.body.dataset.ready = '1';
}

init().catch((e) => setStatus(`cannot start: ${e.message}`));
