// The side panels: driver quality and hold reason, contact, learner, the events list.

const kEvents = 100;

function fmt(v, digits = 3) {
  if (v === null || v === undefined) return '-';
  if (typeof v === 'number') return Number.isInteger(v) ? String(v) : v.toFixed(digits);
  return String(v);
}

function table(el, rows) {
  el.replaceChildren(...rows.map(([k, v, cls]) => {
    const tr = document.createElement('tr');
    const a = document.createElement('td');
    const b = document.createElement('td');
    a.textContent = k;
    b.textContent = fmt(v);
    if (cls) b.className = cls;
    tr.append(a, b);
    return tr;
  }));
}

export function showDriver(d) {
  const el = document.getElementById('driver');
  if (!d) { table(el, [['LWR_FRI_STATE', 'none yet']]); return; }
  const q = d.quality;
  table(el, [
    ['quality', q, q === 'PERFECT' || q === 'OK' ? 'ok' : 'bad'],
    ['holding', d.holding ? `yes: ${d.hold_reason}` : 'no', d.holding ? 'warn' : 'ok'],
    ['answer rate', d.answer_rate], ['latency (s)', d.latency], ['jitter (s)', d.jitter],
    ['commands accepted', d.commands_accepted], ['rejected', d.commands_rejected],
    ['stale', d.commands_stale], ['clamped', d.commands_clamped], ['hold events', d.hold_events],
  ]);
}

export function showContact(c) {
  const el = document.getElementById('contact');
  if (!c) { table(el, [['TTC_STATUS', 'none yet']]); return; }
  table(el, [
    ['contact link', c.contact_link || 'none'], ['||f_e|| (N)', c.force_norm],
    ['desired stack', c.stack_names[c.desired_stack]],
    ['EE error (m)', c.ee_position_error], ['null-space error (m)', c.ns_link ? c.ns_error : null],
    ['step (us)', c.step_time_ns / 1000], ['overruns', c.overruns], ['rejected inputs', c.rejected_inputs],
  ]);
}

export function showLearner(l) {
  const el = document.getElementById('learner');
  if (!l) { table(el, [['LEARNER_STATUS', 'none yet']]); return; }
  const rows = [['busy', l.busy ? 'yes' : 'no']];
  for (const p of l.primitives) {
    rows.push([`${p.name} v${p.version}`, `${p.num_demonstrations} demos, queue ${p.queue_length}, ` +
               `${fmt(p.last_update_duration)} s, LL ${fmt(p.log_likelihood, 1)}` +
               (p.errors ? `, ${p.errors} errors: ${p.last_error}` : '')]);
  }
  table(el, rows);
}

// SIM_WORLD: per obstacle, the nearest link and its distance (m; negative: overlapping).
export function showWorld(w) {
  const el = document.getElementById('world');
  if (!w || !w.obstacles.length) { table(el, [['SIM_WORLD', w ? 'no obstacles' : 'none yet']]); return; }
  const n = w.obstacles.length;
  table(el, w.obstacles.map((o, j) => {
    let best = null;
    w.link_names.forEach((l, i) => {
      const d = w.link_obstacle_distance[i * n + j];
      if (best === null || d < best.d) best = { l, d };
    });
    return [o.name, best ? `${best.l} ${best.d.toFixed(3)} m` : '-', best && best.d < 0.05 ? 'warn' : ''];
  }));
}

function describe(ev) {
  switch (ev.channel) {
    case 'PRIMITIVE': return `PRIMITIVE ${ev.name} v${ev.version} (${ev.generation_method}, ${fmt(ev.duration, 2)} s)`;
    case 'DEMONSTRATION': return `DEMONSTRATION ${ev.primitive} ${ev.kind} ${ev.id} (${ev.num_samples} samples)`;
    case 'TEACH_COMMAND': {
      const params = ev.param_names.map((n, i) => `${n}=${ev.param_values[i]}`).join(' ');
      return `TEACH_COMMAND #${ev.sequence} ${ev.command} ${ev.primitive} ${params}`.trim();
    }
    case 'SIM_PUSH': return `SIM_PUSH ${ev.link} [${ev.force.map((f) => f.toFixed(1))}] N for ${ev.duration} s`;
    case 'LEARNER_STATUS': return `learner: ${ev.event}`;
    default: return ev.channel;
  }
}

export function addEvent(ev) {
  if (ev.channel === 'LEARNER_STATUS' && !ev.event) return;
  const list = document.getElementById('events');
  const li = document.createElement('li');
  li.textContent = `${fmt(ev.utime > 0 ? ev.utime * 1e-6 : null, 3)} s  ${describe(ev)}`;
  list.prepend(li);
  while (list.children.length > kEvents) list.lastChild.remove();
}
