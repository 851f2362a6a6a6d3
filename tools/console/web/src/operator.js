// The operator panel: commands as kitt-teach's words over the WebSocket ({"id", "command"}),
// the bridge checks, sends and resends them on TEACH_COMMAND and answers with "reply" messages
// (status sent / taken / refused / no_reply / invalid). Parameters are checked against the
// limits the bridge sends in "hello" (core/operator_params) before anything is sent; the
// bridge checks again. STOP: the button, Space (not while typing in a field) or Esc (anywhere).

const kReplies = 50;

export class OperatorPanel {
  constructor(send) {
    this.send = send;      // (object) => bool: false when not connected
    // Ids unique across browsers (each sees every browser's replies).
    this.prefix = Math.random().toString(36).slice(2, 8);
    this.nextId = 1;
    this.params = [];      // [{name, receiver, min, max, unit, what, limit}] from "hello"
    this.replies = [];     // every reply message received, oldest first (for scripts and tests)
    this.items = new Map(); // id -> <li> of this page's commands
    const $ = (id) => document.getElementById(id);
    const name = () => $('primitive-name').value.trim();
    const withName = (verb) => () => {
      const n = name();
      if (!/^[A-Za-z0-9_.-]+$/.test(n)) { this.note(`${verb}: the primitive name '${n}' is not a word`, 'bad'); return; }
      this.command(`${verb} ${n}`);
    };
    $('stop').addEventListener('click', () => this.command('stop'));
    $('home').addEventListener('click', () => this.command('home'));
    $('cmd-teach').addEventListener('click', () => this.command('teach'));
    $('cmd-record-start').addEventListener('click', withName('record start'));
    $('cmd-record-stop').addEventListener('click', withName('record stop'));
    $('cmd-fit').addEventListener('click', withName('fit'));
    $('cmd-execute').addEventListener('click', withName('execute'));
    $('cmd-set').addEventListener('click', () => this.setParams());
    window.addEventListener('keydown', (e) => {
      const typing = e.target instanceof HTMLElement &&
        (e.target.tagName === 'INPUT' || e.target.tagName === 'TEXTAREA' || e.target.isContentEditable);
      if (e.key === 'Escape' || (e.key === ' ' && !typing)) {
        e.preventDefault();
        this.command('stop');
      }
    });
  }

  // The parameter fields, from the bridge's table.
  setParamTable(params) {
    this.params = params;
    const box = document.getElementById('params');
    box.replaceChildren(...params.map((p) => {
      const label = document.createElement('label');
      label.title = `${p.what} (${p.receiver}; ${p.limit}${p.unit ? ` ${p.unit}` : ''})`;
      label.append(`${p.name} `);
      const input = document.createElement('input');
      input.id = `param-${p.name}`;
      input.type = 'text';
      input.placeholder = p.unit || '-';
      input.addEventListener('input', () => input.classList.toggle('bad', !!this.checkOne(p, input.value)));
      label.append(input);
      return label;
    }));
  }

  // "" when TEXT is a number within P's limits, else why not.
  checkOne(p, text) {
    if (text.trim() === '') return '';
    const v = Number(text);
    const unit = p.unit ? ` ${p.unit}` : '';
    if (!Number.isFinite(v)) return `${p.name}: '${text}' is not a number`;
    if (v < p.min || (p.max !== null && v > p.max)) return `${p.name} = ${v}: expected ${p.limit}${unit}`;
    return '';
  }

  setParams() {
    const words = [];
    const values = {};
    for (const p of this.params) {
      const text = document.getElementById(`param-${p.name}`).value;
      const why = this.checkOne(p, text);
      if (why) { this.note(`not sent: ${why}`, 'bad'); return; }
      if (text.trim() !== '') { words.push(`${p.name}=${Number(text)}`); values[p.name] = Number(text); }
    }
    if (!words.length) { this.note('no parameter entered', 'warn'); return; }
    if ('fi' in values && 'fs' in values && values.fs < values.fi) {
      this.note(`not sent: fs = ${values.fs} is below fi = ${values.fi}: expected fs >= fi`, 'bad');
      return;
    }
    this.command(`set ${words.join(' ')}`);
  }

  note(text, cls = '') {
    const el = document.getElementById('param-note');
    el.textContent = text;
    el.className = `note ${cls}`;
  }

  command(words) {
    const id = `${this.prefix}-${this.nextId++}`;
    const li = document.createElement('li');
    li.dataset.id = String(id);
    this.items.set(id, li);
    this.show(li, { text: words, status: this.send({ id, command: words }) ? 'sending' : 'not connected', message: '' });
    const list = document.getElementById('replies');
    list.prepend(li);
    while (list.children.length > kReplies) list.lastChild.remove();
    return id;
  }

  show(li, r) {
    const cls = { taken: 'ok', sent: 'warn', sending: 'warn', refused: 'bad', no_reply: 'bad',
                  invalid: 'bad', 'not connected': 'bad' }[r.status] || '';
    li.className = `reply ${cls}`;
    li.dataset.status = r.status;
    const label = { taken: 'TAKEN', refused: 'REFUSED', no_reply: 'NO REPLY', invalid: 'NOT SENT',
                    sent: 'sent, waiting', sending: 'sending' }[r.status] || r.status;
    li.textContent = `${r.text}: ${label}${r.message ? ` (${r.message})` : ''}`;
  }

  // A "reply" message of the bridge: this page's commands update their line, another browser's
  // get one of their own.
  onReply(r) {
    this.replies.push(r);
    let li = this.items.get(r.id);
    if (!li) {
      li = document.createElement('li');
      document.getElementById('replies').prepend(li);
    }
    this.show(li, r);
  }
}
