// CSV of a run directory (engine/run_recorder.hpp): a header line, then rows of numbers
// (telemetry_<vehicle>.csv) or of mixed cells (avatars.csv). No quoting is used by the
// recorder; a last line cut short (a run stopped while writing) is skipped and reported.

export interface NumericCsv {
  header: string[];
  rows: number;
  columns: Float64Array[]; // per header column
  skipped: number[]; // 1-based line numbers of malformed rows
}

export function parseNumericCsv(text: string, source = 'csv'): NumericCsv {
  const lines = splitLines(text);
  if (lines.length === 0 || lines[0].trim() === '') throw new Error(`${source}: empty file (no header line)`);
  const header = lines[0].split(',').map((h) => h.trim());
  const good: number[][] = [];
  const skipped: number[] = [];
  for (let i = 1; i < lines.length; i++) {
    const line = lines[i];
    if (line.trim() === '') continue;
    const cells = line.split(',');
    if (cells.length !== header.length) {
      skipped.push(i + 1);
      continue;
    }
    const row = new Array<number>(cells.length);
    let ok = true;
    for (let c = 0; c < cells.length; c++) {
      const s = cells[c].trim();
      const v = s === '' ? NaN : Number(s);
      if (Number.isNaN(v) && s.toLowerCase() !== 'nan') {
        ok = false;
        break;
      }
      row[c] = v;
    }
    if (ok) good.push(row);
    else skipped.push(i + 1);
  }
  const columns = header.map((_, c) => Float64Array.from(good, (r) => r[c]));
  return { header, rows: good.length, columns, skipped };
}

export interface RecordCsv {
  header: string[];
  records: string[][];
  skipped: number[];
}

export function parseRecordCsv(text: string, source = 'csv'): RecordCsv {
  const lines = splitLines(text);
  if (lines.length === 0 || lines[0].trim() === '') throw new Error(`${source}: empty file (no header line)`);
  const header = lines[0].split(',').map((h) => h.trim());
  const records: string[][] = [];
  const skipped: number[] = [];
  for (let i = 1; i < lines.length; i++) {
    if (lines[i].trim() === '') continue;
    const cells = lines[i].split(',').map((c) => c.trim());
    if (cells.length !== header.length) skipped.push(i + 1);
    else records.push(cells);
  }
  return { header, records, skipped };
}

function splitLines(text: string): string[] {
  return text.replace(/\r\n?/g, '\n').split('\n');
}
