// whsumo run viewer. Decodes the embedded arrays (see whsumo/metrics/viewer.py for the blob
// layout), draws the floor once into an offscreen canvas and, per animation frame, that image,
// the heat overlay, the selected robot's trail and every robot as a rotated rectangle batched by
// colour (one path per colour keeps 1000+ robots cheap). window.whsumoViewer is the test hook.
// Names from the run (stations, states) reach the page only through textContent, never as HTML.
"use strict";
(() => {
  // the robot states in their code order (whsumo.plan.robots), the field's task models' last
  const STATE_COLOURS = ["#7f7f7f", "#1f77b4", "#17becf", "#ff7f0e", "#2ca02c", "#9467bd",
                         "#8c564b", "#e377c2", "#bcbd22", "#aec7e8"];
  const HELD = "#e6b800", DELAYED = "#d62728", DISCONNECTED = "#000000";
  const COLOURS = [...STATE_COLOURS, HELD, DELAYED, DISCONNECTED];  // colour codes
  const FLAG_CODE = STATE_COLOURS.length;  // the colour code of the first flag (held)
  // Stations in pale tints of their kind: a robot's saturated state colour and its dark outline
  // stand out on any of them (a blue robot on a blue robot station was lost at 5 x 4 px).
  const STATION_COLOURS = ["#dde8f2", "#f6e7d2", "#e2efd4"];  // robot, task, working
  const STATION_EDGE = ["#3a78b0", "#d08a2c", "#5a9a1c"];
  const LANE = "#dcdcdc", JUNCTION = "#c4c4c4", SECTOR = "#3c78d8";
  const OUTLINE = "#1a1a1a";
  // On the paper's 160 m floor a 0.8 x 0.6 m robot is ~5 x 4 px: draw it at least 8 x 6, outlined.
  const MIN_LENGTH_PX = 8, MIN_WIDTH_PX = 6;
  const HEAT_RGB = [230, 40, 20];
  const heatAlpha = (h) => (h > 0 ? 0.08 + 0.6 * h / 255 : 0);  // h: the file's 0-255 heat
  const TRAIL_FRAMES = 300;

  const hook = { ready: false, error: null, loadMs: null };
  window.whsumoViewer = hook;
  const $ = (id) => document.getElementById(id);
  const status = $("status");

  function fail(err) {
    hook.error = String(err && err.message || err);
    status.textContent = "Cannot show this run: " + hook.error;
    console.error(err);
  }

  function base64Bytes(text) {
    if (Uint8Array.fromBase64) return Uint8Array.fromBase64(text);
    const raw = atob(text);
    const out = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
    return out;
  }

  async function decode() {
    if (typeof DecompressionStream === "undefined") {
      throw new Error("this browser has no DecompressionStream (use a current Chromium, " +
                      "Firefox or Safari)");
    }
    const packed = base64Bytes($("whsumo-data").textContent.trim());
    const stream = new Blob([packed]).stream().pipeThrough(new DecompressionStream("deflate"));
    const buffer = await new Response(stream).arrayBuffer();
    const headerLength = new DataView(buffer).getUint32(0, true);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 8, headerLength)));
    const kinds = { uint8: Uint8Array, uint16: Uint16Array, int16: Int16Array,
                    int32: Int32Array, float32: Float32Array, float64: Float64Array };
    const arrays = {};
    for (const [name, spec] of Object.entries(header.arrays)) {
      const Kind = kinds[spec.dtype];
      const count = spec.shape.reduce((a, b) => a * b, 1);
      const array = new Kind(buffer, spec.offset, count);
      if (spec.delta) {  // per-robot time differences (mod 2^16): add them back up
        const frames = spec.shape[1];
        for (let r = 0; r < spec.shape[0]; r++) {
          const base = r * frames;
          for (let k = 1; k < frames; k++) array[base + k] += array[base + k - 1];
        }
      }
      arrays[name] = array;
    }
    return { meta: header.meta, a: arrays };
  }

  async function main() {
    const { meta, a } = await decode();
    const T = meta.frames, N = meta.robots, unit = meta.xy_unit_m, cellM = meta.cell_m;
    const [floorW, floorH] = meta.floor_m;
    const nCells = meta.cells, nSectors = meta.sectors;
    const canvas = $("view"), ctx = canvas.getContext("2d", { alpha: false });
    const bg = document.createElement("canvas"), bgCtx = bg.getContext("2d", { alpha: false });
    let dpr = 1, cssW = 1, cssH = 1, fit = 1, zoom = 1, panX = 0, panY = 0;
    let scale = 1, ox = 0, oy = 0;  // CSS px = (ox + x * scale, oy + (floorH - y) * scale)
    let t = Math.min(T - 1, meta.start_frame || 0), playing = false, selected = -1, showHeat = false, dirty = true, last = null;
    let shownFrame = -1;
    let draws = 0, drawMs = 0;
    const stepsPerFrame = T > 1 ? Math.max(1, (a.steps[T - 1] - a.steps[0]) / (T - 1)) : 1;
    const slider = $("slider");
    slider.max = String(T - 1);

    // Sector membership as one path of cell squares per sector, built once (metres).
    const gridKey = (c, r) => c * 65536 + r;
    const cellAt = new Map();
    for (let c = 0; c < nCells; c++) cellAt.set(gridKey(a.cell_xy[2 * c], a.cell_xy[2 * c + 1]), c);

    function layoutView() {
      const rect = canvas.getBoundingClientRect();
      dpr = window.devicePixelRatio || 1;
      cssW = Math.max(1, rect.width); cssH = Math.max(1, rect.height);
      canvas.width = Math.round(cssW * dpr); canvas.height = Math.round(cssH * dpr);
      bg.width = canvas.width; bg.height = canvas.height;
      const margin = 12;
      fit = Math.min((cssW - 2 * margin) / floorW, (cssH - 2 * margin) / floorH);
      scale = fit * zoom;
      ox = (cssW - floorW * scale) / 2 + panX;
      oy = (cssH - floorH * scale) / 2 + panY;
      drawFloor();
      dirty = true;
    }

    const px = (x) => ox + x * scale;
    const py = (y) => oy + (floorH - y) * scale;

    function drawFloor() {
      const g = bgCtx;
      g.setTransform(1, 0, 0, 1, 0, 0);
      g.fillStyle = "#ffffff"; g.fillRect(0, 0, bg.width, bg.height);
      g.setTransform(dpr, 0, 0, dpr, 0, 0);
      g.fillStyle = "#f7f7f7";
      g.fillRect(px(0), py(floorH), floorW * scale, floorH * scale);
      g.strokeStyle = "#999"; g.lineWidth = 1;
      g.strokeRect(px(0), py(floorH), floorW * scale, floorH * scale);
      const side = cellM * scale, gap = side >= 6 ? 0.5 : 0;
      const kindFill = [LANE, JUNCTION, "#ffffff"];
      for (let kind = 0; kind < 3; kind++) {
        g.fillStyle = kindFill[kind];
        g.beginPath();
        for (let c = 0; c < nCells; c++) {
          if (a.cell_kind[c] !== kind) continue;
          g.rect(px(a.cell_xy[2 * c] * cellM) + gap, py((a.cell_xy[2 * c + 1] + 1) * cellM) + gap,
                 side - 2 * gap, side - 2 * gap);
        }
        g.fill();
      }
      // Stations: the bay filled in its kind's colour, outlined darker.
      for (let kind = 0; kind < 3; kind++) {
        g.beginPath();
        for (let s = 0; s < meta.stations; s++) {
          if (a.station_kind[s] !== kind) continue;
          const c = a.station_cell[s];
          g.rect(px(a.cell_xy[2 * c] * cellM) + gap, py((a.cell_xy[2 * c + 1] + 1) * cellM) + gap,
                 side - 2 * gap, side - 2 * gap);
        }
        g.fillStyle = STATION_COLOURS[kind]; g.fill();
        if (side >= 4) { g.strokeStyle = STATION_EDGE[kind]; g.lineWidth = 1; g.stroke(); }
      }
      // Lane directions, once cells are big enough to show them.
      if (side >= 10) {
        g.strokeStyle = "#a8a8a8"; g.lineWidth = 1; g.beginPath();
        for (let m = 0; m < meta.moves; m++) {
          const u = a.moves[2 * m], v = a.moves[2 * m + 1];
          if (a.cell_kind[u] !== 0 || a.cell_kind[v] === 2) continue;
          const x0 = px((a.cell_xy[2 * u] + 0.5) * cellM), y0 = py((a.cell_xy[2 * u + 1] + 0.5) * cellM);
          const x1 = px((a.cell_xy[2 * v] + 0.5) * cellM), y1 = py((a.cell_xy[2 * v + 1] + 0.5) * cellM);
          const dx = (x1 - x0) * 0.3, dy = (y1 - y0) * 0.3;
          g.moveTo(x0 - dx, y0 - dy); g.lineTo(x0 + dx, y0 + dy);
          g.lineTo(x0 + dx * 0.4 - dy * 0.5, y0 + dy * 0.4 + dx * 0.5);
        }
        g.stroke();
      }
      // Sector outlines: every cell side whose neighbour is in another sector or off the floor.
      g.strokeStyle = SECTOR; g.lineWidth = Math.max(1, Math.min(2, side / 8)); g.beginPath();
      const sides = [[1, 0, 1, 0, 1, 1], [-1, 0, 0, 0, 0, 1], [0, 1, 0, 1, 1, 1], [0, -1, 0, 0, 1, 0]];
      for (let c = 0; c < nCells; c++) {
        const s = a.cell_sector[c];
        if (s < 0) continue;
        const cx = a.cell_xy[2 * c], cy = a.cell_xy[2 * c + 1];
        for (const [dx, dy, ax, ay, bx, by] of sides) {
          const n = cellAt.get(gridKey(cx + dx, cy + dy));
          if (n !== undefined && a.cell_sector[n] === s) continue;
          g.moveTo(px((cx + ax) * cellM), py((cy + ay) * cellM));
          g.lineTo(px((cx + bx) * cellM), py((cy + by) * cellM));
        }
      }
      g.stroke();
      sectorPaths = null;
    }

    let sectorPaths = null;
    function heatPaths() {  // one Path2D of cell squares per sector, in current CSS pixels
      const paths = Array.from({ length: nSectors }, () => new Path2D());
      const side = cellM * scale;
      for (let c = 0; c < nCells; c++) {
        const s = a.cell_sector[c];
        if (s >= 0) paths[s].rect(px(a.cell_xy[2 * c] * cellM), py((a.cell_xy[2 * c + 1] + 1) * cellM), side, side);
      }
      return paths;
    }

    // Robot i at frame k lives at index i * T + k (robot-major: each robot's series is contiguous).
    const at = (i, k) => i * T + k;
    function colourCode(i, k) {
      const f = a.flags[at(i, k)];
      if (f & 4) return FLAG_CODE + 2;
      if (f & 2) return FLAG_CODE + 1;
      if (f & 1) return FLAG_CODE;
      return a.state[at(i, k)];
    }
    function position(i, time) {  // metres, interpolated between frames while playing
      const k = Math.min(T - 1, Math.floor(time)), f = time - k;
      let x = a.x[at(i, k)], y = a.y[at(i, k)];
      if (f > 0 && k + 1 < T) {
        const x1 = a.x[at(i, k + 1)], y1 = a.y[at(i, k + 1)];
        x += (x1 - x) * f; y += (y1 - y) * f;
      }
      return [x * unit, y * unit];
    }
    const cosT = new Float32Array(256), sinT = new Float32Array(256);  // heading is 256ths of a turn
    for (let h = 0; h < 256; h++) { cosT[h] = Math.cos(h * Math.PI / 128); sinT[h] = Math.sin(h * Math.PI / 128); }
    const lengthPx = () => Math.max(MIN_LENGTH_PX, meta.robot_m[0] * scale);
    const widthPx = () => Math.max(MIN_WIDTH_PX, meta.robot_m[1] * scale);

    function draw() {
      const t0 = performance.now();
      const k = Math.min(T - 1, Math.floor(t));
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      ctx.drawImage(bg, 0, 0);
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      if (showHeat) {
        sectorPaths = sectorPaths || heatPaths();
        for (let s = 0; s < nSectors; s++) {
          const h = a.sector_heat[k * nSectors + s];
          if (h === 0) continue;
          ctx.fillStyle = `rgba(${HEAT_RGB.join(", ")}, ${heatAlpha(h).toFixed(3)})`;
          ctx.fill(sectorPaths[s]);
        }
      }
      if (selected >= 0) drawSelection(k);
      const L = lengthPx(), W = widthPx();
      const codes = new Uint8Array(N);
      for (let i = 0; i < N; i++) codes[i] = colourCode(i, k);
      const front = L >= 14;
      ctx.strokeStyle = OUTLINE; ctx.lineWidth = 1; ctx.lineJoin = "miter";
      for (let code = 0; code < COLOURS.length; code++) {
        ctx.beginPath();
        let any = false;
        for (let i = 0; i < N; i++) {
          if (codes[i] !== code) continue;
          any = true;
          const [xm, ym] = position(i, t);
          const cx = px(xm), cy = py(ym), h = a.heading[at(i, k)];
          const ux = cosT[h] * L / 2, uy = -sinT[h] * L / 2, vx = sinT[h] * W / 2, vy = cosT[h] * W / 2;
          ctx.moveTo(cx + ux + vx, cy + uy + vy); ctx.lineTo(cx + ux - vx, cy + uy - vy);
          ctx.lineTo(cx - ux - vx, cy - uy - vy); ctx.lineTo(cx - ux + vx, cy - uy + vy);
          ctx.closePath();
        }
        if (any) { ctx.fillStyle = COLOURS[code]; ctx.fill(); ctx.stroke(); }
      }
      if (front) {  // a pale band at the front shows the heading; the centre keeps its colour
        ctx.beginPath();
        for (let i = 0; i < N; i++) {
          const [xm, ym] = position(i, t);
          const cx = px(xm), cy = py(ym), h = a.heading[at(i, k)];
          const ux = cosT[h] * L / 2, uy = -sinT[h] * L / 2, vx = sinT[h] * W / 2, vy = cosT[h] * W / 2;
          ctx.moveTo(cx + ux + vx, cy + uy + vy); ctx.lineTo(cx + ux - vx, cy + uy - vy);
          ctx.lineTo(cx + ux * 0.55 - vx, cy + uy * 0.55 - vy); ctx.lineTo(cx + ux * 0.55 + vx, cy + uy * 0.55 + vy);
          ctx.closePath();
        }
        ctx.fillStyle = "rgba(255, 255, 255, 0.55)"; ctx.fill();
      }
      if (selected >= 0) {
        drawTargets(k);
        const [xm, ym] = position(selected, t);
        ctx.strokeStyle = "#000"; ctx.lineWidth = 2; ctx.beginPath();
        ctx.arc(px(xm), py(ym), Math.max(L, W) / 2 + 4, 0, 2 * Math.PI); ctx.stroke();
      }
      if (k !== shownFrame) { showCounters(k); shownFrame = k; }
      draws += 1; drawMs += performance.now() - t0;
    }

    function drawSelection(k) {
      const r = selected;
      ctx.lineWidth = 2; ctx.strokeStyle = "rgba(0, 0, 0, 0.55)"; ctx.beginPath();
      for (let j = Math.max(0, k - TRAIL_FRAMES); j <= k; j++) {
        const x = px(a.x[at(r, j)] * unit), y = py(a.y[at(r, j)] * unit);
        if (j === Math.max(0, k - TRAIL_FRAMES)) ctx.moveTo(x, y); else ctx.lineTo(x, y);
      }
      ctx.stroke();
      ctx.setLineDash([4, 4]); ctx.strokeStyle = "rgba(0, 0, 0, 0.35)"; ctx.beginPath();
      for (let j = k; j < Math.min(T, k + TRAIL_FRAMES); j++) {
        const x = px(a.x[at(r, j)] * unit), y = py(a.y[at(r, j)] * unit);
        if (j === k) ctx.moveTo(x, y); else ctx.lineTo(x, y);
      }
      ctx.stroke(); ctx.setLineDash([]);
    }

    function drawTargets(k) {  // rings on the selected robot's pickup and working stations
      const task = a.task[at(selected, k)];
      if (task >= 0) {
        const ends = [[a.task_pickup[task], STATION_EDGE[1]], [a.task_working[task], STATION_EDGE[2]]];
        for (const [s, colour] of ends) {
          if (s < 0) continue;
          const c = a.station_cell[s];
          const x = px((a.cell_xy[2 * c] + 0.5) * cellM), y = py((a.cell_xy[2 * c + 1] + 0.5) * cellM);
          ctx.strokeStyle = colour; ctx.lineWidth = 3; ctx.beginPath();
          ctx.arc(x, y, Math.max(7, cellM * scale * 0.9), 0, 2 * Math.PI); ctx.stroke();
        }
      }
    }

    const flagText = (f) => [f & 1 ? "held" : "", f & 2 ? "delayed" : "", f & 4 ? "disconnected" : ""]
      .filter(Boolean).join(", ") || "none";
    const stationName = (s) => (s >= 0 ? meta.station_names[s] : "?");
    const when = (v) => (v >= 0 ? stepText(v) : "-");

    // Seconds where a person reads a time: "step 120 (2:00)" when the control step is known.
    const stepS = meta.control_step_s;
    function clock(step) {
      if (stepS === null || stepS === undefined || step < 0) return "";
      const s = step * stepS, m = Math.floor(s / 60), rest = s - 60 * m;
      const secs = Number.isInteger(rest) ? String(rest) : rest.toFixed(1);
      return m > 0 ? `${m}:${secs.padStart(Number.isInteger(rest) ? 2 : 4, "0")}` : `${secs} s`;
    }
    const stepText = (step) => { const c = clock(step); return c ? `${step} (${c})` : String(step); };

    function showCounters(k) {
      $("steplabel").textContent = "step " + stepText(a.steps[k]);
      $("c-step").textContent = String(a.steps[k]);
      $("c-time").textContent = clock(a.steps[k]) || "-";
      meta.counters.forEach((name, j) => { $("c-" + name).textContent = String(a.counters[j * T + k]); });
      if (!playing) slider.value = String(k);
      showRobot(k);
    }

    function showRobot(k) {
      const box = $("robot");
      if (selected < 0) return;
      const r = selected, task = a.task[at(r, k)];
      const [xm, ym] = position(r, k);
      const rows = [["robot", String(r)], ["state", meta.state_names[a.state[at(r, k)]]],
        ["flags", flagText(a.flags[at(r, k)])],
        ["at", `${xm.toFixed(2)}, ${ym.toFixed(2)} m`],
        ["heading", `${(a.heading[at(r, k)] * 360 / 256).toFixed(0)}°`],
        ["task", task >= 0 ? String(task) : "none"]];
      if (task >= 0) {
        rows.push(["pickup", stationName(a.task_pickup[task])],
                  ["working", stationName(a.task_working[task])],
                  ["published", when(a.task_published[task])], ["assigned", when(a.task_assigned[task])],
                  ["picked", when(a.task_picked[task])], ["finished", when(a.task_finished[task])]);
      }
      const table = document.createElement("table");
      for (const [n, v] of rows) {
        const row = table.insertRow(), name = row.insertCell(), value = row.insertCell();
        name.textContent = n; value.textContent = v; value.className = "mono"; value.id = "r-" + n;
      }
      const clear = document.createElement("button");
      clear.id = "unpick"; clear.type = "button"; clear.textContent = "clear";
      clear.onclick = () => select(-1);
      box.replaceChildren(table, clear);
    }

    const pickPrompt = $("robot").cloneNode(true);  // "Click a robot, or pick id [ ]"
    function select(i) {
      selected = i >= 0 && i < N ? i : -1;
      if (selected < 0) {
        $("robot").replaceWith(pickPrompt.cloneNode(true));
        bindPick();
      } else {
        showRobot(Math.min(T - 1, Math.floor(t)));  // at once: the panel answers the click
      }
      dirty = true;
    }
    function bindPick() {
      const box = $("pick");
      if (box) box.onchange = () => select(parseInt(box.value, 10));
    }
    bindPick();

    function frameOfStep(step) {  // the last frame at or before `step`
      let lo = 0, hi = T - 1;
      while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (a.steps[mid] <= step) lo = mid; else hi = mid - 1; }
      return lo;
    }
    function seekFrame(k) { t = Math.max(0, Math.min(T - 1, k)); slider.value = String(Math.floor(t)); dirty = true; }
    function setPlaying(on) {
      playing = on && T > 1;
      if (playing && t >= T - 1) t = 0;
      $("play").textContent = playing ? "\u275a\u275a" : "\u25b6";
      last = null; dirty = true;
    }
    const speed = () => parseFloat($("speed").value) / stepsPerFrame;  // frames per second

    function tick(now) {
      if (playing) {
        if (last !== null) t += (now - last) / 1000 * speed();
        if (t >= T - 1) { t = T - 1; setPlaying(false); }
        slider.value = String(Math.floor(t));
        dirty = true;
      }
      last = now;
      if (dirty) { dirty = false; draw(); }
      requestAnimationFrame(tick);
    }

    // Controls.
    $("play").onclick = () => setPlaying(!playing);
    slider.oninput = () => { setPlaying(false); seekFrame(parseInt(slider.value, 10)); };
    $("heat").onchange = () => { showHeat = $("heat").checked; showScale(); dirty = true; };
    $("speed").onchange = () => { dirty = true; };
    window.addEventListener("keydown", (e) => {
      if (e.target.tagName === "INPUT" && e.target.type === "number") return;
      if (e.key === " ") { e.preventDefault(); setPlaying(!playing); }
      if (e.key === "ArrowRight") { setPlaying(false); seekFrame(Math.floor(t) + 1); }
      if (e.key === "ArrowLeft") { setPlaying(false); seekFrame(Math.ceil(t) - 1); }
    });
    let drag = null;
    canvas.addEventListener("mousedown", (e) => { drag = { x: e.clientX, y: e.clientY, moved: false }; });
    window.addEventListener("mousemove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 3 || drag.moved) {
        drag.moved = true; panX += dx; panY += dy; drag.x = e.clientX; drag.y = e.clientY; layoutView();
      }
    });
    window.addEventListener("mouseup", (e) => {
      if (drag && !drag.moved && e.target === canvas) pickAt(e.clientX, e.clientY);
      drag = null;
    });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      const rect = canvas.getBoundingClientRect();
      const mx = e.clientX - rect.left, my = e.clientY - rect.top;
      const xm = (mx - ox) / scale, ym = floorH - (my - oy) / scale;
      zoom = Math.max(0.5, Math.min(200, zoom * Math.exp(-e.deltaY * 0.0015)));
      const s = fit * zoom;  // keep the point under the mouse where it is
      panX += mx - ((cssW - floorW * s) / 2 + panX + xm * s);
      panY += my - ((cssH - floorH * s) / 2 + panY + (floorH - ym) * s);
      layoutView();
    }, { passive: false });
    canvas.addEventListener("dblclick", () => { zoom = 1; panX = 0; panY = 0; layoutView(); });

    function pickAt(clientX, clientY) {
      const rect = canvas.getBoundingClientRect();
      const mx = clientX - rect.left, my = clientY - rect.top;
      let best = -1, bestD = Math.max(8, lengthPx());
      for (let i = 0; i < N; i++) {
        const [xm, ym] = position(i, t);
        const d = Math.hypot(px(xm) - mx, py(ym) - my);
        if (d < bestD) { best = i; bestD = d; }
      }
      select(best);
    }

    new ResizeObserver(layoutView).observe(canvas);
    layoutView();
    buildLegend();
    draw(); dirty = false;  // "ready" means the first frame is on screen
    requestAnimationFrame(tick);

    function buildLegend() {
      const items = meta.state_names.map((n, i) => [STATE_COLOURS[i], n.replace("_", " ")]);
      items.push([HELD, "held (waits this step)"], [DELAYED, "delayed (motion fault)"],
                 [DISCONNECTED, "disconnected (no radio link)"]);
      ["robot", "task", "working"].forEach((n, i) => items.push([STATION_COLOURS[i], n + " station"]));
      $("legend").replaceChildren(...items.map(([colour, name]) => {
        const li = document.createElement("li"), swatch = document.createElement("i");
        swatch.style.background = colour;
        li.append(swatch, document.createTextNode(name));
        return li;
      }));
    }

    // The heat overlay's colour scale: the overlay itself drawn over a lane, 0 to full scale.
    function drawScale() {
      const bar = $("heatbar"), g = bar.getContext("2d", { alpha: false });
      const w = bar.clientWidth, h = bar.clientHeight, r = window.devicePixelRatio || 1;
      bar.width = Math.round(w * r); bar.height = Math.round(h * r);
      g.setTransform(r, 0, 0, r, 0, 0);
      g.fillStyle = LANE; g.fillRect(0, 0, w, h);
      for (let x = 0; x < w; x++) {
        const value = Math.round(255 * x / Math.max(1, w - 1));
        g.fillStyle = `rgba(${HEAT_RGB.join(", ")}, ${heatAlpha(value).toFixed(3)})`;
        g.fillRect(x, 0, 1, h);
      }
      const full = meta.heat_full_scale;
      $("heat-lo").textContent = "0";
      $("heat-mid").textContent = String(+(full / 2).toFixed(2));
      $("heat-hi").textContent = String(+full.toFixed(2)) + (full === 1 ? " (full)" : "");
    }
    function showScale() {
      $("heatscale").hidden = !showHeat;
      if (showHeat) drawScale();
    }

    Object.assign(hook, {
      frames: T, robots: N, steps: Array.from(a.steps), colours: COLOURS.slice(),
      startFrame: Math.min(T - 1, meta.start_frame || 0), heatRgb: HEAT_RGB.slice(),
      seek(step) { setPlaying(false); seekFrame(frameOfStep(step)); draw(); dirty = false; return hook.frame(); },
      seekFrame(k) { setPlaying(false); seekFrame(k); draw(); dirty = false; return hook.frame(); },
      frame() { const k = Math.min(T - 1, Math.floor(t)); return { frame: k, step: a.steps[k], time: t, playing }; },
      play() { setPlaying(true); }, pause() { setPlaying(false); },
      setHeat(on) { $("heat").checked = !!on; showHeat = !!on; showScale(); dirty = true; },
      setSpeed(stepsPerSecond) { $("speed").value = String(stepsPerSecond); },
      select(i) { select(i); draw(); dirty = false; },
      selected() { return selected; },
      transform() {
        const rect = canvas.getBoundingClientRect();
        return { scale, ox: ox + rect.left, oy: oy + rect.top, floorH, dpr, unit };
      },
      robotPixel(i) {  // page CSS pixels of robot i's centre as drawn now
        const rect = canvas.getBoundingClientRect(), [xm, ym] = position(i, t);
        return { x: rect.left + px(xm), y: rect.top + py(ym), xm, ym };
      },
      colourOf(i) { return COLOURS[colourCode(i, Math.min(T - 1, Math.floor(t)))]; },
      stats() { return { draws, drawMs }; },
    });
    hook.loadMs = performance.now();
    hook.ready = true;
    status.textContent = "";
  }

  main().catch(fail);
})();
