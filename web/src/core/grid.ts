// Binary certainty-grid frames (server/grid_codec.py): [u32 header length][JSON header][payload].

export interface GridFrame {
  rows: number;
  cols: number;
  cells: Uint8Array;
  originX: number;
  originY: number;
  cellM: number;
  limit: number;
}

interface GridHeader {
  type: "grid_full" | "grid_delta";
  shape: [number, number];
  cell_m: number;
  origin_xy_m: [number, number];
  limit: number;
  count: number;
}

export function decodeGrid(data: ArrayBuffer, previous: GridFrame | null): GridFrame | null {
  const view = new DataView(data);
  const n = view.getUint32(0, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(data, 4, n))) as GridHeader;
  const payload = 4 + n;
  const [rows, cols] = header.shape;
  const [originX, originY] = header.origin_xy_m;
  if (header.type === "grid_full") {
    const cells = new Uint8Array(data.slice(payload, payload + rows * cols));
    return { rows, cols, cells, originX, originY, cellM: header.cell_m, limit: header.limit };
  }
  if (previous === null || previous.originX !== originX || previous.originY !== originY) {
    return previous; // a delta without its base: wait for the next full frame
  }
  const cells = previous.cells.slice();
  const idx = new Uint32Array(data.slice(payload, payload + 4 * header.count));
  const vals = new Uint8Array(data, payload + 4 * header.count, header.count);
  for (let i = 0; i < header.count; i++) {
    const at = idx[i];
    const v = vals[i];
    if (at !== undefined && v !== undefined) cells[at] = v;
  }
  return { ...previous, cells };
}
