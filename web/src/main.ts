// Entry point: the websocket URL (same host and port as the page; ?ws=URL overrides it for
// development), the token (?token=... or kept for this tab), then the app.
import './style.css';
import { App } from './ui/app';

function wsUrl(): string {
  const q = new URLSearchParams(location.search);
  const override = q.get('ws');
  if (override) return override;
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  return `${proto}//${location.host}/`;
}

function initialToken(): string | null {
  const q = new URLSearchParams(location.search);
  const t = q.get('token');
  if (t) {
    // keep it for reloads of this tab but take it out of the address bar
    try {
      sessionStorage.setItem('phui.token', t);
    } catch {
      /* storage unavailable */
    }
    q.delete('token');
    const rest = q.toString();
    history.replaceState(null, '', location.pathname + (rest ? '?' + rest : '') + location.hash);
    return t;
  }
  try {
    return sessionStorage.getItem('phui.token');
  } catch {
    return null;
  }
}

const root = document.getElementById('app');
if (!root) throw new Error('index.html has no #app');
const app = new App(root, wsUrl());
app.start(initialToken());
