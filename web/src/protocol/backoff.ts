// Reconnect schedule: exponential backoff with a cap and a bounded jitter.
// (attempt k = 0, 1, 2, ..., options, r in [0, 1)) => delay before connection attempt k+1, ms

export interface BackoffOptions {
  initial_ms: number; // delay after the first failure
  factor: number; // growth per failed attempt
  max_ms: number; // cap
  jitter: number; // relative spread in [0, 1): delay · (1 ± jitter), so clients restarted together spread out
}

export const DEFAULT_BACKOFF: BackoffOptions = { initial_ms: 250, factor: 2, max_ms: 5000, jitter: 0.2 };

export function backoffDelay(attempt: number, o: BackoffOptions = DEFAULT_BACKOFF, r = 0.5): number {
  const k = Math.max(0, Math.floor(attempt));
  const base = Math.min(o.max_ms, o.initial_ms * Math.pow(o.factor, Math.min(k, 60)));
  const jitter = Math.min(Math.max(o.jitter, 0), 0.99);
  const rr = Math.min(Math.max(r, 0), 1);
  return base * (1 + jitter * (2 * rr - 1));
}
