// The stack parameters the page tunes live through `set_params` (docs/vehicle-params.md):
// where each lives in the vehicle-params JSON, its unit, and a slider range. The range is
// a UI convenience only: typed values outside it go to the server, which is the judge
// (its refusal is shown next to the control).

export interface NumberTunable {
  key: string;
  kind: 'number';
  label: string; // paper symbol
  unit: string;
  section: 'observer' | 'splitter' | 'admittance' | 'tracker';
  field: string;
  min: number;
  max: number;
  step: number;
  paper: string;
}

export interface ChoiceTunable {
  key: string;
  kind: 'choice';
  label: string;
  section: 'splitter';
  field: string;
  choices: string[];
  paper: string;
}

export interface FlagTunable {
  key: string;
  kind: 'flag';
  label: string;
  section: 'tracker';
  fields: string[]; // set together
  paper: string;
}

export type Tunable = NumberTunable | ChoiceTunable | FlagTunable;

export const TUNABLES: readonly Tunable[] = [
  { key: 'sigma', kind: 'number', label: 'σ', unit: 'N/m', section: 'admittance', field: 'sigma_Npm', min: 0, max: 2, step: 0.01, paper: 'stiffness Σ = σ·I3, eq. 40' },
  { key: 'delta', kind: 'number', label: 'δ', unit: 'N·s/m', section: 'admittance', field: 'delta_Nspm', min: 0, max: 10, step: 0.1, paper: 'damping Δ = δ·I3, eq. 40' },
  { key: 'mu', kind: 'number', label: 'μ', unit: 'kg', section: 'admittance', field: 'mu_kg', min: 0.1, max: 5, step: 0.05, paper: 'virtual mass, eq. 39' },
  { key: 't_f', kind: 'number', label: 't_f', unit: 's', section: 'admittance', field: 't_f_s', min: 0.05, max: 2, step: 0.01, paper: 'low-pass of ΣF̂_int, eq. 38' },
  { key: 'K_I', kind: 'number', label: 'K_I', unit: '1/s', section: 'observer', field: 'K_I', min: 0.5, max: 50, step: 0.5, paper: 'observer gain, eq. 20' },
  { key: 'w', kind: 'number', label: 'w', unit: '', section: 'splitter', field: 'w', min: 1, max: 500, step: 1, paper: 'disturbance weight, eq. 29' },
  { key: 'solver', kind: 'choice', label: 'solver', section: 'splitter', field: 'solver', choices: ['fast', 'cgal'], paper: '§5.2' },
  { key: 'feedforward', kind: 'flag', label: 'feedforward', section: 'tracker', fields: ['feedforward_force', 'feedforward_torque'], paper: '−F̂_dis, −τ̂_dis, eq. 41, 46' },
];

export function tunable(key: string): Tunable {
  const t = TUNABLES.find((x) => x.key === key);
  if (!t) throw new Error(`unknown tunable "${key}"`);
  return t;
}

// The set_params `params` patch that sets one tunable.
export function patchFor(key: string, value: number | string | boolean): Record<string, Record<string, unknown>> {
  const t = tunable(key);
  if (t.kind === 'number') {
    if (typeof value !== 'number') throw new Error(`${key}: expected a number`);
    return { [t.section]: { [t.field]: value } };
  }
  if (t.kind === 'choice') {
    if (typeof value !== 'string') throw new Error(`${key}: expected a string`);
    return { [t.section]: { [t.field]: value } };
  }
  if (typeof value !== 'boolean') throw new Error(`${key}: expected a boolean`);
  return { [t.section]: Object.fromEntries(t.fields.map((f) => [f, value])) };
}

// The current value of a tunable in a get_params reply (`params`, the full vehicle-params
// JSON). Per-axis values ([3] or [6]) read as their first entry; `uniform` says whether
// all axes agree. null if absent.
export function valueIn(
  params: unknown,
  key: string,
): { value: number | string | boolean; uniform: boolean } | null {
  const t = tunable(key);
  const section = (params as Record<string, Record<string, unknown>> | null)?.[t.section];
  if (!section || typeof section !== 'object') return null;
  if (t.kind === 'flag') {
    const vals = t.fields.map((f) => section[f]);
    if (!vals.every((v) => typeof v === 'boolean')) return null;
    return { value: vals.every(Boolean), uniform: vals.every((v) => v === vals[0]) };
  }
  const v = section[t.field];
  if (t.kind === 'choice') return typeof v === 'string' ? { value: v, uniform: true } : null;
  if (typeof v === 'number') return { value: v, uniform: true };
  if (Array.isArray(v) && v.length > 0 && v.every((x) => typeof x === 'number'))
    return { value: v[0] as number, uniform: v.every((x) => x === v[0]) };
  return null;
}
