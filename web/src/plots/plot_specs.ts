// What the plot column shows for the selected vehicle (columns of state/plot_rows.ts):
// forces in H against their ground truth, the button states as in the paper's Fig. 5 a–c,
// the admittance reference p_a, ṗ_a, p̈_a, the tracking error, τ̂_dis.

export interface PlotSeriesSpec {
  col: string;
  label: string;
  color: string;
  dash?: number[];
  width?: number;
}

export interface PlotSpec {
  id: string;
  title: string;
  unit: string;
  kind: 'lines' | 'buttons';
  series: PlotSeriesSpec[];
  min_span: number; // smallest y range shown (a zero signal is not blown up to noise)
}

const X = '#ef5350', Y = '#66bb6a', Z = '#42a5f5';

function estimateVsTruth(id: string, title: string, est: string, truth: string, min_span: number): PlotSpec {
  return {
    id,
    title,
    unit: 'N',
    kind: 'lines',
    min_span,
    series: [
      { col: `${est}.x`, label: 'x̂', color: X },
      { col: `${est}.y`, label: 'ŷ', color: Y },
      { col: `${est}.z`, label: 'ẑ', color: Z },
      { col: `${truth}.x`, label: 'x true', color: X, dash: [5, 4], width: 1 },
      { col: `${truth}.y`, label: 'y true', color: Y, dash: [5, 4], width: 1 },
      { col: `${truth}.z`, label: 'z true', color: Z, dash: [5, 4], width: 1 },
    ],
  };
}

function xyz(id: string, title: string, unit: string, col: string, min_span: number): PlotSpec {
  return {
    id,
    title,
    unit,
    kind: 'lines',
    min_span,
    series: [
      { col: `${col}.x`, label: 'x', color: X },
      { col: `${col}.y`, label: 'y', color: Y },
      { col: `${col}.z`, label: 'z', color: Z },
    ],
  };
}

export const PLOT_SPECS: readonly PlotSpec[] = [
  estimateVsTruth('F_int', 'F̂_int vs true F_int (H)', 'F_int_H', 'F_int_true_H', 1),
  estimateVsTruth('F_dis', 'F̂_dis vs true F_dis (H)', 'F_dis_H', 'F_dis_true_H', 1),
  { id: 'buttons', title: 'buttons s_i (Fig. 5 a–c)', unit: '', kind: 'buttons', min_span: 1, series: [] },
  xyz('p_a', 'admittance reference p_a (W)', 'm', 'p_a_W', 0.2),
  xyz('v_a', 'ṗ_a (W)', 'm/s', 'v_a_W', 0.2),
  xyz('a_a', 'p̈_a (W)', 'm/s²', 'a_a_W', 0.2),
  xyz('err', 'tracking error p − p_a (W)', 'm', 'err_p_a', 0.05),
  xyz('tau_dis', 'τ̂_dis (B)', 'N·m', 'tau_dis_B', 0.05),
];

// y range of a plot: the data's range padded by 8 %, at least min_span wide, finite
export function yRange(min: number, max: number, min_span: number): [number, number] {
  if (!Number.isFinite(min) || !Number.isFinite(max)) return [-min_span / 2, min_span / 2];
  const pad = (max - min) * 0.08;
  let lo = min - pad, hi = max + pad;
  if (hi - lo < min_span) {
    const c = (lo + hi) / 2;
    lo = c - min_span / 2;
    hi = c + min_span / 2;
  }
  return [lo, hi];
}
