// Tiny DOM helpers (no framework): element creation and labelled inputs with a refusal
// slot next to them.

type Attrs = Record<string, string | number | boolean | undefined | ((ev: Event) => void)>;

export function h<K extends keyof HTMLElementTagNameMap>(tag: K, attrs: Attrs = {}, ...children: (Node | string | null | undefined)[]): HTMLElementTagNameMap[K] {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === false) continue;
    if (typeof v === 'function') el.addEventListener(k.replace(/^on/, ''), v as EventListener);
    else if (k === 'class') el.className = String(v);
    else if (k === 'text') el.textContent = String(v);
    else if (v === true) el.setAttribute(k, '');
    else el.setAttribute(k, String(v));
  }
  for (const c of children) if (c !== null && c !== undefined) el.append(c);
  return el;
}

// The message slot of a control: shows the server's refusal (or a short ok).
export class Feedback {
  readonly el: HTMLSpanElement;
  private timer: ReturnType<typeof setTimeout> | null = null;
  constructor(name: string) {
    this.el = h('span', { class: 'feedback', 'data-feedback': name, role: 'status' });
  }
  error(message: string): void {
    this.clearTimer();
    this.el.className = 'feedback error';
    this.el.textContent = message;
    this.el.title = message;
  }
  ok(text = '✓'): void {
    this.clearTimer();
    this.el.className = 'feedback ok';
    this.el.textContent = text;
    this.el.title = '';
    this.timer = setTimeout(() => {
      if (this.el.classList.contains('ok')) this.clear();
    }, 1500);
  }
  clear(): void {
    this.clearTimer();
    this.el.className = 'feedback';
    this.el.textContent = '';
    this.el.title = '';
  }
  get text(): string {
    return this.el.textContent ?? '';
  }
  get isError(): boolean {
    return this.el.classList.contains('error');
  }
  private clearTimer(): void {
    if (this.timer) clearTimeout(this.timer);
    this.timer = null;
  }
}

export function numberInput(name: string, value: number, step: number, min?: number, max?: number): HTMLInputElement {
  return h('input', { type: 'number', name, value, step, min, max, class: 'num', 'data-control': name });
}

export function fmt(x: number | null | undefined, digits = 2): string {
  return typeof x === 'number' && Number.isFinite(x) ? x.toFixed(digits) : '–';
}
