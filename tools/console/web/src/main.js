// kitt-console's page: one WebSocket (/ws) from the bridge; messages "hello", "state", "world",
// "event" (tools/console/README.md). window.kittConsole exposes what the page received, for
// scripts and the browser test.

import { ArmScene } from './scene.js';
import { Plots } from './plots.js';
import { addEvent, showContact, showDriver, showLearner, showWorld } from './panels.js';
import { OperatorPanel } from './operator.js';

const kc = {
  connected: false,
  robotLoaded: false,
  lastUtime: -1,          // µs of the latest LWR_STATUS shown
  jointNames: [],
  jointPositions: [],     // rad, as received
  frames: 0,              // state frames received
  events: 0,              // events received
  errors: [],             // what went wrong on the page
  lastState: null,        // the latest "state" message
  // true: new states are not applied (a still picture for a script's screenshots; they are
  // still counted in frames, and the newest is applied when it is set false again)
  held: false,
  panelsUtime: -1,        // utime of the state the side tables show
  modelJointAngles: () => (scene ? scene.jointAngles(kc.jointNames) : []),
  // What the 3-D view shows of the contact: the highlighted link, the f_e arrow (world frame).
  contact: () => (scene ? scene.contactShown() : null),
  // What it shows of the simulated gripper's part (world frame): where, held, the last put down.
  part: () => (scene ? scene.partShown() : null),
  send: (obj) => {
    if (!ws || ws.readyState !== WebSocket.OPEN) return false;
    ws.send(JSON.stringify(obj));
    return true;
  },
  // The operator panel's replies (every "reply" message, oldest first).
  replies: () => (panel ? panel.replies : []),
  // When each state was first drawn: [{utime, q, recv_ms, wall_ms}] (the newest 1000; the wall
  // clock, ms since 1970, when its frame arrived and after the render that showed it), for the
  // follow-lag test.
  drawn: [],
};
window.kittConsole = kc;

let scene = null;
let plots = null;
let ws = null;
let pendingState = null;
let panel = null;
let undrawn = null;  // the state set on the model and not yet drawn
let latestState = null;  // the newest "state" frame not yet applied
let lastPanels = -1e9;   // performance.now() of the last update of the side tables
let panelTimer = null;   // the next update of the side tables, when one is due
let panelState = null;   // the state it shows

function fail(what, err) {
  const text = `${what}: ${err && err.message ? err.message : err}`;
  kc.errors.push(text);
  console.error(text);
}

try {
  scene = new ArmScene(document.getElementById('view'));
} catch (e) {
  fail('3-D view (WebGL)', e);
}
try {
  panel = new OperatorPanel((obj) => kc.send(obj));
} catch (e) {
  fail('operator panel', e);
}
if (scene) {
  scene.beforeRender = () => {
    if (!latestState || kc.held) return;
    const s = latestState;
    latestState = null;
    applyState(s);
  };
  scene.onRendered = () => {
    if (!undrawn) return;
    kc.drawn.push({ ...undrawn, wall_ms: performance.timeOrigin + performance.now() });
    if (kc.drawn.length > 1000) kc.drawn.shift();
    undrawn = null;
  };
}
try {
  plots = new Plots();
} catch (e) {
  fail('plots', e);
}

function applyState(s) {
  kc.lastState = s;
  kc.lastUtime = s.utime;
  kc.jointNames = s.joint_names;
  kc.jointPositions = s.joint_position;
  document.getElementById('mode').textContent = s.mode || '-';
  document.getElementById('utime').textContent = s.utime >= 0 ? (s.utime * 1e-6).toFixed(3) : '-';
  const c = s.controller;
  document.getElementById('primitive').textContent =
    c && c.primitive ? `${c.primitive} v${c.primitive_version} at ${c.execution_time.toFixed(2)} s` : '-';
  if (scene && kc.robotLoaded) {
    if (s.joint_position.length) {
      scene.setJoints(s.joint_names, s.joint_position);
      undrawn = { utime: s.utime, q: s.joint_position, recv_ms: s.recv_ms };
    }
    scene.setGhost(s.joint_names, s.command ? s.command.joint_position : null);
    scene.setContact(c);
  } else {
    pendingState = s;
  }
  if (plots) plots.onState(s);
  // The tables at most 10 times a second, always ending with the newest state (enough to read;
  // a rebuild per frame costs the page's main thread, which also takes the stream).
  panelState = s;
  if (!panelTimer) panelTimer = setTimeout(showPanels, Math.max(0, lastPanels + 100 - performance.now()));
}

function showPanels() {
  panelTimer = null;
  lastPanels = performance.now();
  showDriver(panelState.driver);
  showContact(panelState.controller);
  showLearner(panelState.learner);
  kc.panelsUtime = panelState.utime;
}

function applyEvent(ev) {
  kc.events += 1;
  if (scene && ev.channel === 'PRIMITIVE') scene.addPrimitive(ev);
  if (scene && ev.channel === 'DEMONSTRATION') scene.addDemonstration(ev);
  if (plots && ev.channel === 'TEACH_COMMAND' && ev.command === 'SET_PARAMS') plots.setParams(ev.param_names, ev.param_values);
  addEvent(ev);
}

async function onHello(h) {
  if (scene && !kc.robotLoaded) {
    try {
      await scene.loadRobot(h.robot.urdf);
      kc.robotLoaded = true;
    } catch (e) {
      fail(`robot ${h.robot.urdf}`, e);
    }
  }
  for (const versions of Object.values(h.primitives)) versions.forEach((v) => scene && scene.addPrimitive(v));
  for (const d of h.demonstrations) if (scene) scene.addDemonstration(d);
  for (const ev of h.events) addEvent(ev);
  if (panel && h.operator_params) panel.setParamTable(h.operator_params);
  if (h.world && scene) scene.setWorld(h.world);
  showWorld(h.world);
  applyState(pendingState && pendingState.utime > h.state.utime ? pendingState : h.state);
  pendingState = null;
}

function connect() {
  const conn = document.getElementById('connection');
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onopen = () => { kc.connected = true; conn.textContent = 'live'; conn.className = 'ok'; };
  ws.onclose = () => {
    kc.connected = false;
    conn.textContent = 'disconnected, retrying';
    conn.className = 'bad';
    setTimeout(connect, 1000);
  };
  ws.onmessage = (m) => {
    let msg;
    try {
      msg = JSON.parse(m.data);
    } catch (e) {
      fail('message', e);
      return;
    }
    if (msg.type === 'hello') onHello(msg);
    else if (msg.type === 'state') {
      // Applied just before the next draw, the newest only: a busy page skips states instead
      // of falling behind the bus.
      kc.frames += 1;
      msg.recv_ms = performance.timeOrigin + performance.now();
      if (scene || kc.held) latestState = msg; else applyState(msg);
    }
    else if (msg.type === 'world') { if (scene) scene.setWorld(msg); showWorld(msg); }
    else if (msg.type === 'event') applyEvent(msg);
    else if (msg.type === 'reply') { if (panel) panel.onReply(msg); }
  };
}

connect();
