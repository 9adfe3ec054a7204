// hyperbary studio: the page.  No build step, no dependency: plain ES2017, WebGL for the deformed image,
// a 2-D canvas for cages, tilings and fields.  The server (hyperbary.studio) computes every map; the page
// draws.  Disk coordinates everywhere: the image covers [-1, 1]^2 with y up (hyperbary.deform.warp).
"use strict";
(function () {
  const $ = (id) => document.getElementById(id);
  const KINDS = ["mean_value", "wachspress", "discrete_harmonic"];
  const HANDLE = 7, PICK = 14;                    // handle radius and pick distance, CSS pixels

  const studio = (window.studio = {
    ready: false, framesRendered: 0, view: null,
    state: () => views[studio.view].state(),
    set: (s) => views[studio.view].set(s || {}),
    handleScreenPosition: (i) => views[studio.view].handle(i),
    imageDataURL: () => fetch(imageURL()).then((r) => r.blob()).then(blobToDataURL),
    exportWarp: () => views.deform.exportWarp(),
    // milliseconds per frame of the current view's drawing alone (n frames, GPU work included): a diagnostic
    benchmark: (n = 20) => { const t = performance.now(); for (let i = 0; i < n; i++) views[studio.view].paint();
      if (studio.view === "deform") gl.finish(); else octx.getImageData(0, 0, 1, 1); return (performance.now() - t) / n; },
    // the picture drawn (the current mesh, drawn again in this task: the WebGL buffer is not preserved)
    pictureDataURL: () => (studio.view === "deform" ? (renderer.draw(), gl.canvas) : overlay).toDataURL("image/png"),
  });

  // ------------------------------------------------------------------ geometry of the disk
  const klein = (u) => { const d = 1 + u[0] * u[0] + u[1] * u[1]; return [2 * u[0] / d, 2 * u[1] / d]; };
  const fromKlein = (k) => { const r = 1 + Math.sqrt(Math.max(0, 1 - k[0] * k[0] - k[1] * k[1])); return [k[0] / r, k[1] / r]; };
  // points of the geodesic a -> b (a chord of the Klein model), b excluded
  function geodesic(a, b, m) {
    const ka = klein(a), kb = klein(b), out = [];
    for (let i = 0; i < m; i++) { const t = i / m; out.push(fromKlein([ka[0] + t * (kb[0] - ka[0]), ka[1] + t * (kb[1] - ka[1])])); }
    return out;
  }
  const chordMidpoint = (a, b) => { const ka = klein(a), kb = klein(b); return fromKlein([(ka[0] + kb[0]) / 2, (ka[1] + kb[1]) / 2]); };
  function clampDisk(u, r = 0.985) { const n = Math.hypot(u[0], u[1]); return n > r ? [u[0] * r / n, u[1] * r / n] : u; }
  // Moebius maps of the disk as complex 2x2 matrices [ar, ai, br, bi, cr, ci, dr, di]: z -> (a z + b)/(c z + d)
  const translation = (x, y) => [1, 0, x, y, x, -y, 1, 0];           // z -> (z + a)/(1 + conj(a) z)
  function compose(M, N) {                                             // M o N
    const m = (p, q, r, s) => [p[0] * q[0] - p[1] * q[1] + r[0] * s[0] - r[1] * s[1], p[0] * q[1] + p[1] * q[0] + r[0] * s[1] + r[1] * s[0]];
    const A = [M[0], M[1]], B = [M[2], M[3]], C = [M[4], M[5]], D = [M[6], M[7]];
    const a = [N[0], N[1]], b = [N[2], N[3]], c = [N[4], N[5]], d = [N[6], N[7]];
    const R = [...m(A, a, B, c), ...m(A, b, B, d), ...m(C, a, D, c), ...m(C, b, D, d)];
    const s = Math.hypot(R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7]);
    return R.map((v) => v / s);
  }
  function mobius(M, x, y) {
    const nr = M[0] * x - M[1] * y + M[2], ni = M[0] * y + M[1] * x + M[3];
    const dr = M[4] * x - M[5] * y + M[6], di = M[4] * y + M[5] * x + M[7];
    const q = dr * dr + di * di;
    return [(nr * dr + ni * di) / q, (ni * dr - nr * di) / q];
  }
  const dist = (u, v) => {                                             // hyperbolic distance in the disk
    const du = (u[0] - v[0]) ** 2 + (u[1] - v[1]) ** 2;
    return Math.acosh(1 + 2 * du / ((1 - u[0] ** 2 - u[1] ** 2) * (1 - v[0] ** 2 - v[1] ** 2)));
  };

  // ------------------------------------------------------------------ page layout: the stage square
  const stage = $("stage"), overlay = $("overlay"), octx = overlay.getContext("2d");
  let S = 512, dpr = 1;
  function layout() {
    dpr = window.devicePixelRatio || 1;
    const r = stage.getBoundingClientRect();
    S = Math.max(240, Math.floor(Math.min(r.width, r.height) - 36));
    for (const c of [overlay, $("gl")]) {
      c.style.width = c.style.height = S + "px";
      c.style.left = Math.round((r.width - S) / 2) + "px"; c.style.top = Math.round((r.height - S) / 2) + "px";
      c.width = c.height = Math.round(S * dpr);
    }
  }
  const toCanvas = (u) => [(u[0] + 1) / 2 * overlay.width, (1 - u[1]) / 2 * overlay.height];
  function fromEvent(e) {
    const r = overlay.getBoundingClientRect();
    return [2 * (e.clientX - r.left) / r.width - 1, 1 - 2 * (e.clientY - r.top) / r.height];
  }
  function toPage(u) {
    const r = overlay.getBoundingClientRect();
    return [r.left + window.scrollX + (u[0] + 1) / 2 * r.width, r.top + window.scrollY + (1 - u[1]) / 2 * r.height];
  }
  function nearest(points, e) {                                        // index of the point within PICK px, or -1
    const r = overlay.getBoundingClientRect(); let best = -1, bd = PICK;
    points.forEach((u, i) => {
      const d = Math.hypot(r.left + (u[0] + 1) / 2 * r.width - e.clientX, r.top + (1 - u[1]) / 2 * r.height - e.clientY);
      if (d < bd) { bd = d; best = i; }
    });
    return best;
  }
  function diskBackground(ctx, fill) {
    const W = overlay.width;
    ctx.beginPath(); ctx.arc(W / 2, W / 2, W / 2 - 1, 0, 2 * Math.PI);
    if (fill) { ctx.fillStyle = fill; ctx.fill(); }
    ctx.lineWidth = 1.5 * dpr; ctx.strokeStyle = "#9aa0ad"; ctx.stroke();
  }
  function polygonPath(ctx, P, m = 24, M = null) {
    ctx.beginPath();
    P.forEach((a, i) => geodesic(a, P[(i + 1) % P.length], m).forEach((u, j) => {
      const v = M ? mobius(M, u[0], u[1]) : u; const c = toCanvas(v);
      (i === 0 && j === 0) ? ctx.moveTo(c[0], c[1]) : ctx.lineTo(c[0], c[1]);
    }));
    ctx.closePath();
  }
  function handles(ctx, P, colour, filled, selected = -1) {
    P.forEach((u, i) => {
      const c = toCanvas(u), r = (i === selected ? 1.5 : 1) * HANDLE * dpr;
      ctx.beginPath(); ctx.arc(c[0], c[1], r, 0, 2 * Math.PI);
      ctx.fillStyle = filled ? colour : "#fff"; ctx.fill();
      ctx.lineWidth = 2 * dpr; ctx.strokeStyle = filled ? "#fff" : colour; ctx.stroke();
    });
  }

  // ------------------------------------------------------------------ messages
  function showMessage(text, note = false) {
    const m = $("message"); m.textContent = text; m.hidden = false; m.classList.toggle("note", note);
  }
  function clearMessage() { $("message").hidden = true; $("message").textContent = ""; }
  const blobToDataURL = (b) => new Promise((ok, fail) => { const r = new FileReader(); r.onload = () => ok(r.result); r.onerror = fail; r.readAsDataURL(b); });
  function download(name, blob) {
    const a = document.createElement("a"); a.href = URL.createObjectURL(blob); a.download = name;
    document.body.appendChild(a); a.click(); a.remove(); setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }

  // ------------------------------------------------------------------ the WebSocket: requests and binary frames
  let socket = null, nextId = 1;
  const pending = new Map(), channels = {};
  function decodeFrame(buf) {
    const n = new DataView(buf).getUint32(0, true);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
    const T = { float32: Float32Array, float64: Float64Array, uint32: Uint32Array }, arrays = {};
    let at = 4 + n;
    for (const s of header.arrays) {
      const C = T[s.dtype], bytes = s.shape.reduce((a, b) => a * b, 1) * C.BYTES_PER_ELEMENT;
      arrays[s.name] = new C(buf.slice(at, at + bytes)); at += bytes;   // a copy: float64 needs 8-byte alignment
    }
    return { header, arrays };
  }
  function connect() {
    return new Promise((ok) => {
      const s = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws");
      s.binaryType = "arraybuffer";
      s.onopen = () => { socket = s; $("status").textContent = "connected"; ok(); };
      s.onclose = () => {
        socket = null; $("status").textContent = "disconnected: retrying…";
        for (const [, p] of pending) p.fail(new Error("the connection to the studio server closed"));
        pending.clear(); for (const c of Object.values(channels)) c.busy = 0;
        setTimeout(() => connect().then(() => views[studio.view].enter(info)), 1000);
      };
      s.onmessage = (ev) => {
        const r = typeof ev.data === "string" ? { header: JSON.parse(ev.data), arrays: null } : decodeFrame(ev.data);
        const p = pending.get(r.header.id); if (!p) return;
        pending.delete(r.header.id);
        r.header.op === "error" ? p.fail(Object.assign(new Error(r.header.message), { studio: true })) : p.ok(r);
      };
    });
  }
  function request(msg) {
    const id = nextId++;
    return new Promise((ok, fail) => {
      if (!socket) { fail(new Error("not connected to the studio server")); return; }
      pending.set(id, { ok, fail }); socket.send(JSON.stringify(Object.assign({}, msg, { id })));
    });
  }
  // A live channel: at most `depth` requests in flight (answers come back in order on the one socket); while
  // they are, the latest state waits and goes next, so a drag never queues stale frames.  done() resolves once
  // an answer reflecting the state at call time arrived.
  function channel(name, build, onFrame, onError, depth = 1) {
    const c = channels[name] = { busy: 0, again: false, sent: 0, waiters: [] };
    function go() {
      c.busy++; c.again = false; const seq = ++c.sent;
      request(build()).then(onFrame, (e) => onError(e)).finally(() => {
        c.busy = Math.max(0, c.busy - 1);
        c.waiters = c.waiters.filter((w) => (seq >= w.seq ? (w.ok(), false) : true));
        if (c.again && c.busy < depth) go();
      });
    }
    c.update = () => (c.busy >= depth ? (c.again = true) : go());
    c.done = () => new Promise((ok) => { c.waiters.push({ seq: c.sent + (c.again ? 1 : 0), ok }); if (!c.busy && !c.again) ok(); });
    return c;
  }
  function reportError(e) { showMessage(e.message || String(e)); }

  // ------------------------------------------------------------------ WebGL: the textured mesh
  const gl = (function () {
    const canvas = $("gl");
    // no multisampling and no preserved buffer: each costs frames where WebGL runs on the CPU (SwiftShader);
    // the overlay draws the cages' edges smoothly, and pictureDataURL redraws before it reads
    const opts = { preserveDrawingBuffer: false, antialias: false, premultipliedAlpha: false };
    let g = canvas.getContext("webgl2", opts), v2 = true;
    if (!g) { g = canvas.getContext("webgl", opts); v2 = false; if (g) g.getExtension("OES_element_index_uint"); }
    return g ? Object.assign(g, { v2 }) : null;
  })();
  const renderer = (function () {
    if (!gl) return null;
    const sh = (type, src) => { const s = gl.createShader(type); gl.shaderSource(s, src); gl.compileShader(s); return s; };
    const prog = gl.createProgram();
    gl.attachShader(prog, sh(gl.VERTEX_SHADER, `attribute vec2 a_pos; attribute vec2 a_uv;
      varying vec2 v_uv; varying float v_ok;
      void main() { v_uv = a_uv; v_ok = (abs(a_pos.x) < 3.0 && abs(a_pos.y) < 3.0) ? 1.0 : 0.0;
                    gl_Position = vec4(a_pos, 0.0, 1.0); }`));
    // the image covers [-1, 1]^2 with y up and row 0 at the top: texture t = (1 - y) / 2
    gl.attachShader(prog, sh(gl.FRAGMENT_SHADER, `precision highp float; varying vec2 v_uv; varying float v_ok;
      uniform sampler2D u_tex;
      void main() { if (v_ok < 0.9999) discard;
                    gl_FragColor = texture2D(u_tex, vec2(0.5 * (v_uv.x + 1.0), 0.5 * (1.0 - v_uv.y))); }`));
    gl.linkProgram(prog);
    const aPos = gl.getAttribLocation(prog, "a_pos"), aUv = gl.getAttribLocation(prog, "a_uv");
    const quad = new Float32Array([-1, -1, 1, -1, -1, 1, 1, 1]);
    const buf = { quad: gl.createBuffer(), uv: gl.createBuffer(), pos: gl.createBuffer(), index: gl.createBuffer() };
    gl.bindBuffer(gl.ARRAY_BUFFER, buf.quad); gl.bufferData(gl.ARRAY_BUFFER, quad, gl.STATIC_DRAW);
    const tex = gl.createTexture();
    let nIndex = 0, hasTexture = false;
    return {
      texture(img) {
        gl.bindTexture(gl.TEXTURE_2D, tex);
        gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
        gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, img);
        for (const [k, v] of [[gl.TEXTURE_MIN_FILTER, gl.LINEAR], [gl.TEXTURE_MAG_FILTER, gl.LINEAR],
          [gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE], [gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE]]) gl.texParameteri(gl.TEXTURE_2D, k, v);
        hasTexture = true;
      },
      mesh(uv, index) {
        gl.bindBuffer(gl.ARRAY_BUFFER, buf.uv); gl.bufferData(gl.ARRAY_BUFFER, uv, gl.STATIC_DRAW);
        gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, buf.index); gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, index, gl.STATIC_DRAW);
        nIndex = index.length;
      },
      positions(pos) { gl.bindBuffer(gl.ARRAY_BUFFER, buf.pos); gl.bufferData(gl.ARRAY_BUFFER, pos, gl.DYNAMIC_DRAW); },
      draw() {
        if (!hasTexture) return false;
        gl.viewport(0, 0, gl.canvas.width, gl.canvas.height);
        gl.clearColor(1, 1, 1, 1); gl.clear(gl.COLOR_BUFFER_BIT);
        gl.useProgram(prog); gl.activeTexture(gl.TEXTURE0); gl.bindTexture(gl.TEXTURE_2D, tex);
        gl.uniform1i(gl.getUniformLocation(prog, "u_tex"), 0);
        gl.enableVertexAttribArray(aPos); gl.enableVertexAttribArray(aUv);
        // the image itself (pixels outside the target cage keep their colour, as in warp_image) ...
        gl.bindBuffer(gl.ARRAY_BUFFER, buf.quad);
        gl.vertexAttribPointer(aPos, 2, gl.FLOAT, false, 0, 0); gl.vertexAttribPointer(aUv, 2, gl.FLOAT, false, 0, 0);
        gl.drawArrays(gl.TRIANGLE_STRIP, 0, 4);
        // ... then the source cage's mesh at its images: the deformed picture inside the target cage
        if (nIndex) {
          gl.bindBuffer(gl.ARRAY_BUFFER, buf.pos); gl.vertexAttribPointer(aPos, 2, gl.FLOAT, false, 0, 0);
          gl.bindBuffer(gl.ARRAY_BUFFER, buf.uv); gl.vertexAttribPointer(aUv, 2, gl.FLOAT, false, 0, 0);
          gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, buf.index);
          gl.drawElements(gl.TRIANGLES, nIndex, gl.UNSIGNED_INT, 0);
        }
        return true;
      },
    };
  })();

  let imageVersion = 0;
  const imageURL = () => "/api/image.png?v=" + imageVersion;
  function loadTexture() {
    return new Promise((ok, fail) => {
      const img = new Image();
      img.onload = () => { renderer.texture(img); ok(img); };
      img.onerror = () => fail(new Error("could not load the image from the server"));
      img.src = imageURL();
    });
  }

  // ------------------------------------------------------------------ #deform
  const deform = (function () {
    const st = { source: [], target: [], kind: "mean_value", model: "poincare", showSource: true, error: null };
    let initial = null, drag = null, meshInfo = "", lastMs = 0, t0 = 0, infoAt = -Infinity;
    const live = channel("deform",
      () => { t0 = performance.now(); return { op: "deform", source: st.source, target: st.target, kind: st.kind, model: st.model }; },
      (r) => {
        if (r.arrays.uv) renderer.mesh(r.arrays.uv, r.arrays.index);
        renderer.positions(r.arrays.pos);
        st.error = null; clearMessage();
        lastMs = performance.now() - t0;
        meshInfo = `${r.header.vertices} mesh vertices, ${r.header.triangles} triangles; last update ${lastMs.toFixed(1)} ms`;
        if (studio.view === "deform") schedule(true);
      },
      (e) => { st.error = e.message; if (studio.view === "deform") { showMessage("Cage refused: " + e.message); drawOverlay(); } },
      2);   // two in flight: the server computes the next frame while the page draws this one
    // one browser frame draws what changed since the last: the picture (a new mesh came) and the cages
    let pictureDirty = false, overlayDirty = false, frameAsked = false;
    function schedule(picture) {
      if (picture) pictureDirty = true; else overlayDirty = true;
      if (!frameAsked) { frameAsked = true; requestAnimationFrame(() => { frameAsked = false; if (studio.view === "deform") paint(); }); }
    }
    function paint() {
      if (pictureDirty || !overlayDirty) { if (renderer.draw()) { studio.framesRendered++; studio.ready = true; } }
      pictureDirty = overlayDirty = false;
      drawOverlay();
      // the panel's text at most twice a second: repainting it every frame costs frames on a slow machine
      const now = performance.now();
      if (now - infoAt > 500) { infoAt = now; $("deform-info").textContent = meshInfo; }
    }
    function drawOverlay() {
      octx.clearRect(0, 0, overlay.width, overlay.height);
      diskBackground(octx, null);
      if (st.showSource) {
        octx.setLineDash([6 * dpr, 5 * dpr]); polygonPath(octx, st.source);
        octx.lineWidth = 2 * dpr; octx.strokeStyle = "#2b7bb9"; octx.stroke(); octx.setLineDash([]);
        handles(octx, st.source, "#2b7bb9", false);
      }
      polygonPath(octx, st.target); octx.lineWidth = 2.5 * dpr;
      octx.strokeStyle = st.error ? "#c0392b" : "#d9622b"; octx.stroke();
      handles(octx, st.target, st.error ? "#c0392b" : "#d9622b", true);
    }
    function update() { schedule(false); live.update(); }
    overlay.addEventListener("pointerdown", (e) => {
      if (studio.view !== "deform") return;
      let cage = "target", i = nearest(st.target, e);
      if (i < 0 && st.showSource) { cage = "source"; i = nearest(st.source, e); }
      if (i < 0) return;
      if (e.shiftKey) {
        if (st.source.length > 3) { st.source.splice(i, 1); st.target.splice(i, 1); update(); }
        else showMessage("A cage needs at least 3 vertices.", true);
        return;
      }
      drag = { cage, i }; overlay.setPointerCapture(e.pointerId); overlay.className = "grabbing";
    });
    overlay.addEventListener("pointermove", (e) => {
      if (studio.view !== "deform") return;
      if (!drag) { overlay.className = nearest(st.target, e) >= 0 || (st.showSource && nearest(st.source, e) >= 0) ? "grab" : ""; return; }
      st[drag.cage][drag.i] = clampDisk(fromEvent(e)); update();
    });
    const end = () => { drag = null; overlay.className = ""; };
    overlay.addEventListener("pointerup", (e) => { if (studio.view === "deform") end(); });
    overlay.addEventListener("pointercancel", (e) => { if (studio.view === "deform") end(); });
    overlay.addEventListener("dblclick", (e) => {
      if (studio.view !== "deform") return;
      const u = fromEvent(e); let best = -1, bd = Infinity;
      for (const cage of st.showSource ? [st.target, st.source] : [st.target])
        cage.forEach((a, i) => geodesic(a, cage[(i + 1) % cage.length], 16).forEach((v) => {
          const d = Math.hypot(v[0] - u[0], v[1] - u[1]); if (d < bd) { bd = d; best = i; } }));
      if (best < 0 || bd > 0.08) return;
      if (st.source.length >= 64) { showMessage("The studio takes at most 64 vertices.", true); return; }
      const j = (best + 1) % st.source.length;
      st.source.splice(best + 1, 0, chordMidpoint(st.source[best], st.source[j]));
      st.target.splice(best + 1, 0, chordMidpoint(st.target[best], st.target[j]));
      update();
    });
    $("deform-kind").onchange = (e) => { st.kind = e.target.value; live.update(); };
    $("deform-model").onchange = (e) => { st.model = e.target.value; live.update(); };
    $("show-source").onchange = (e) => { st.showSource = e.target.checked; drawOverlay(); };
    $("reset-cages").onclick = () => { st.source = initial.source.map((p) => p.slice()); st.target = initial.target.map((p) => p.slice()); update(); };
    $("export-png").onclick = () => exportWarp().then((url) => fetch(url)).then((r) => r.blob()).then((b) => download("warp.png", b), () => {});
    $("export-cages").onclick = () => download("cages.json", new Blob([JSON.stringify(
      { source: st.source, target: st.target, kind: st.kind, model: st.model }, null, 1)], { type: "application/json" }));
    $("import-cages").onchange = (e) => {
      const f = e.target.files[0]; e.target.value = ""; if (!f) return;
      if (f.size > 1 << 20) { showMessage("Cages: the file is larger than 1 MB."); return; }
      f.text().then((t) => { let c; try { c = JSON.parse(t); } catch (_) { throw new Error("Cages: the file is not JSON."); }
        if (!c || !Array.isArray(c.source) || !Array.isArray(c.target)) throw new Error("Cages: expected a JSON object with \"source\" and \"target\" lists of [x, y].");
        return set(c); }).catch(reportError);
    };
    $("upload-image").onchange = (e) => {
      const f = e.target.files[0]; e.target.value = ""; if (!f) return;
      showMessage("Uploading " + f.name + "…", true);
      fetch("/api/image", { method: "POST", body: f, headers: { "Content-Type": "application/octet-stream" } })
        .then((r) => r.json().then((j) => { if (!r.ok) throw new Error("Image refused: " + j.error); return j; }))
        .then((j) => { imageVersion = j.version; return loadTexture(); })
        .then(() => { clearMessage(); paint(); }).catch(reportError);
    };
    function exportWarp() {
      if (st.error) { showMessage("Export refused: " + st.error); return Promise.reject(new Error(st.error)); }
      return fetch("/api/warp", { method: "POST", headers: { "Content-Type": "application/json" },
        body: JSON.stringify({ source: st.source, target: st.target, kind: st.kind, model: st.model }) })
        .then((r) => (r.ok ? ((st.exportNote = r.headers.get("X-Hyperbary-Warning")) && showMessage("Exported; " + st.exportNote, true),
          r.blob().then(blobToDataURL)) : r.json().then((j) => { showMessage("Export refused: " + j.error); throw new Error(j.error); })));
    }
    function set(s) {
      const pts = (v) => (Array.isArray(v) ? v.map((p) => [Number(p[0]), Number(p[1])]) : null);
      if (s.source) st.source = pts(s.source);
      if (s.target) st.target = pts(s.target);
      if (s.kind) { st.kind = s.kind; $("deform-kind").value = s.kind; }
      if (s.model) { st.model = s.model; $("deform-model").value = s.model; }
      update();
      // resolves after the browser frame that drew the answer (its callback runs after the drawing one)
      return live.done().then(() => new Promise((ok) => requestAnimationFrame(ok))).then(() => deform.state());
    }
    return {
      exportWarp, set, paint,
      async enter(info) {
        if (!initial) { initial = { source: info.source, target: info.target }; st.source = info.source.map((p) => p.slice()); st.target = info.target.map((p) => p.slice()); }
        if (!renderer) { showMessage("This browser has no WebGL: the live deformation needs it."); return; }
        imageVersion = info.image.version; await loadTexture();
        update(); await live.done(); await new Promise((ok) => requestAnimationFrame(ok));
      },
      resize() { drawOverlay(); if (renderer) paint(); },
      state: () => ({ view: "deform", kind: st.kind, model: st.model, source: st.source.map((p) => p.slice()),
        target: st.target.map((p) => p.slice()), error: st.error, exportNote: st.exportNote || null, lastUpdateMs: lastMs }),
      handle: (i) => toPage(st.target[i]),
    };
  })();

  // ------------------------------------------------------------------ #tiling
  const tiling = (function () {
    const st = { p: 5, q: 4, depth: 3, method: "paper", frame: 0.5, view: [1, 0, 0, 0, 0, 0, 1, 0] };
    let data = null, outline = null, playing = false, drag = null, tPlay = 0, raf = 0;
    const EDGE = 10;                                                   // samples per tile edge
    const live = channel("tiling", () => ({ op: "tiling", p: st.p, q: st.q, depth: st.depth, method: st.method }),
      (r) => {
        const h = r.header, a = r.arrays, [k, T, n] = a && h.arrays.find((s) => s.name === "motif").shape;
        data = { T, p: h.p, k, n, tiles: a.tiles, layers: a.layers, motif: a.motif, side: h.side_length };
        outline = new Float64Array(T * h.p * EDGE * 2);
        for (let t = 0, o = 0; t < T; t++) for (let i = 0; i < h.p; i++) {
          const b = (t * h.p + i) * 2, c = (t * h.p + (i + 1) % h.p) * 2;
          for (const u of geodesic([a.tiles[b], a.tiles[b + 1]], [a.tiles[c], a.tiles[c + 1]], EDGE)) { outline[o++] = u[0]; outline[o++] = u[1]; }
        }
        clearMessage(); if (studio.view === "tiling") paint();
      },
      (e) => { if (studio.view === "tiling") showMessage(e.message); });
    const fill = ["#fbe3d1", "#e9eef6"];
    function paint() {
      if (!data) return;
      const ctx = octx, W = overlay.width, M = st.view, P = data.p, m = P * EDGE;
      ctx.clearRect(0, 0, W, W);
      diskBackground(ctx, "#fff");
      ctx.save(); ctx.beginPath(); ctx.arc(W / 2, W / 2, W / 2 - 1, 0, 2 * Math.PI); ctx.clip();
      ctx.lineJoin = "round"; ctx.lineWidth = Math.max(0.6, 1.1 * dpr); ctx.strokeStyle = "#5a6070";
      for (let t = 0; t < data.T; t++) {
        ctx.beginPath();
        for (let j = 0; j < m; j++) {
          const o = (t * m + j) * 2, v = mobius(M, outline[o], outline[o + 1]);
          const x = (v[0] + 1) / 2 * W, y = (1 - v[1]) / 2 * W; j ? ctx.lineTo(x, y) : ctx.moveTo(x, y);
        }
        ctx.closePath(); ctx.fillStyle = fill[data.layers[t] % 2]; ctx.fill(); ctx.stroke();
      }
      const f = Math.round(st.frame * (data.k - 1)), n = data.n, base = f * data.T * n * 2;
      ctx.lineWidth = Math.max(0.8, 1.6 * dpr); ctx.strokeStyle = "#1f2430"; ctx.fillStyle = "rgba(217, 98, 43, 0.55)";
      for (let t = 0; t < data.T; t++) {
        ctx.beginPath();
        for (let j = 0; j < n; j++) {
          const o = base + (t * n + j) * 2, v = mobius(M, data.motif[o], data.motif[o + 1]);
          const x = (v[0] + 1) / 2 * W, y = (1 - v[1]) / 2 * W; j ? ctx.lineTo(x, y) : ctx.moveTo(x, y);
        }
        ctx.closePath(); ctx.fill(); ctx.stroke();
      }
      ctx.restore();
      studio.framesRendered++; studio.ready = true;
      const c = mobius(M, 0, 0);
      $("tiling-info").textContent = `{${data.p},${st.q}} depth ${st.depth}: ${data.T} tiles, side length ${data.side.toFixed(4)}; ` +
        `the centre tile is at (${c[0].toFixed(3)}, ${c[1].toFixed(3)})`;
    }
    function tileVertices() {
      const out = [];
      for (let t = 0; t < data.T; t++) {
        const tile = [];
        for (let i = 0; i < data.p; i++) { const o = (t * data.p + i) * 2; tile.push(mobius(st.view, data.tiles[o], data.tiles[o + 1])); }
        out.push(tile);
      }
      return out;
    }
    function play(on) {
      playing = on; $("tiling-play").textContent = on ? "Pause" : "Play";
      cancelAnimationFrame(raf);
      if (!on) return;
      let last = performance.now();
      const step = (now) => {
        if (!playing || studio.view !== "tiling") return;
        tPlay = (tPlay + (now - last) / 3000) % 2; last = now;       // 3 s star -> glyph, 3 s back
        st.frame = tPlay < 1 ? tPlay : 2 - tPlay; $("tiling-frame").value = st.frame;
        paint(); raf = requestAnimationFrame(step);
      };
      raf = requestAnimationFrame(step);
    }
    overlay.addEventListener("pointerdown", (e) => {
      if (studio.view !== "tiling") return;
      const z = fromEvent(e); if (z[0] ** 2 + z[1] ** 2 >= 0.97) return;
      drag = { z0: z, view0: st.view }; overlay.setPointerCapture(e.pointerId); overlay.className = "grabbing";
    });
    overlay.addEventListener("pointermove", (e) => {
      if (studio.view !== "tiling" || !drag) return;
      const z = clampDisk(fromEvent(e), 0.97);
      // the point under the mouse follows it: the translation z0 -> 0 -> z, composed with the view at pointerdown
      st.view = compose(translation(z[0], z[1]), compose(translation(-drag.z0[0], -drag.z0[1]), drag.view0));
      if (!playing) requestAnimationFrame(paint);
    });
    overlay.addEventListener("pointerup", () => { if (studio.view === "tiling") { drag = null; overlay.className = "grab"; } });
    const num = (id, key) => ($(id).onchange = (e) => { st[key] = Math.round(Number(e.target.value)); live.update(); });
    num("tiling-p", "p"); num("tiling-q", "q"); num("tiling-depth", "depth");
    $("tiling-method").onchange = (e) => { st.method = e.target.value; live.update(); };
    $("tiling-frame").oninput = (e) => { play(false); st.frame = Number(e.target.value); paint(); };
    $("tiling-play").onclick = () => play(!playing);
    $("tiling-home").onclick = () => { st.view = [1, 0, 0, 0, 0, 0, 1, 0]; paint(); };
    return {
      paint,
      async enter() { overlay.className = "grab"; live.update(); await live.done(); },
      resize: paint,
      set(s) {
        let refetch = false;
        for (const k of ["p", "q", "depth"]) if (s[k] !== undefined) { st[k] = Math.round(Number(s[k])); $("tiling-" + k).value = st[k]; refetch = true; }
        if (s.method) { st.method = s.method; $("tiling-method").value = s.method; refetch = true; }
        if (s.pan) st.view = translation(Number(s.pan[0]), Number(s.pan[1]));
        if (s.frame !== undefined) { st.frame = Math.min(1, Math.max(0, Number(s.frame))); $("tiling-frame").value = st.frame; }
        if (s.playing !== undefined) play(!!s.playing);
        if (refetch) { live.update(); return live.done().then(() => tiling.state()); }
        paint(); return Promise.resolve(tiling.state());
      },
      state() {
        const c = mobius(st.view, 0, 0);
        return { view: "tiling", kind: "mean_value", model: "poincare", source: [], target: [], p: st.p, q: st.q,
          depth: st.depth, method: st.method, frame: st.frame, playing, pan: c,
          tiles: data ? data.T : 0, tileVertices: data ? tileVertices() : [], sideLength: data ? data.side : null };
      },
      handle: () => null,
    };
  })();

  // ------------------------------------------------------------------ #coords
  const coords = (function () {
    const st = { polygon: [], kind: "mean_value", model: "poincare", vertex: 0, error: null };
    let field = null, side = 0, errors = {}, drag = null, hover = null;
    const off = document.createElement("canvas");
    [[0.62, 0.1], [0.5, 1.2], [0.7, 2.2], [0.55, 3.3], [0.66, 4.3], [0.6, 5.3]].forEach(([r, t]) => st.polygon.push([r * Math.cos(t), r * Math.sin(t)]));
    const live = channel("coords", () => ({ op: "coords", polygon: st.polygon, model: st.model }),
      (r) => { field = r.arrays.field; side = r.header.side; errors = r.header.errors; st.error = null; note(); if (studio.view === "coords") paint(); },
      (e) => { st.error = e.message; if (studio.view === "coords") { showMessage("Polygon refused: " + e.message); drawPolygon(); } });
    const probe = channel("probe", () => ({ op: "probe", polygon: st.polygon, point: hover, model: st.model }),
      (r) => table(r.header.values), () => {});
    function note() {
      const e = errors[st.kind];
      e ? showMessage(`${st.kind.replace("_", " ")} coordinates are undefined here: ${e}`, true) : clearMessage();
    }
    const stops = [[-0.25, [59, 76, 192]], [0, [247, 247, 247]], [0.5, [246, 176, 143]], [1, [180, 4, 38]]];
    function colour(v, out, o) {
      v = Math.min(1, Math.max(-0.25, v)); let i = 0; while (i < stops.length - 2 && v > stops[i + 1][0]) i++;
      const [a, ca] = stops[i], [b, cb] = stops[i + 1], t = (v - a) / (b - a);
      for (let c = 0; c < 3; c++) out[o + c] = ca[c] + t * (cb[c] - ca[c]);
      out[o + 3] = 255;
    }
    function paint() {
      if (!field) return;
      const n = st.polygon.length, k = KINDS.indexOf(st.kind), j = Math.min(st.vertex, n - 1);
      off.width = off.height = side;
      const c2 = off.getContext("2d"), img = c2.createImageData(side, side);
      const at = (p) => field[(k * side * side + p) * n + j];
      for (let p = 0; p < side * side; p++) {
        let v = at(p);
        // undefined just outside the polygon (Wachspress, harmonic): a neighbour's value, then the drawing is
        // clipped to the geodesic polygon, so its edge is the polygon's and not the grid's staircase
        if (!Number.isFinite(v)) for (const q of [p - 1, p + 1, p - side, p + side, p - side - 1, p - side + 1, p + side - 1, p + side + 1])
          if (q >= 0 && q < side * side && Number.isFinite(at(q))) { v = at(q); break; }
        if (Number.isFinite(v)) colour(v, img.data, 4 * p); else img.data[4 * p + 3] = 0;
      }
      c2.putImageData(img, 0, 0);
      const W = overlay.width;
      octx.clearRect(0, 0, W, W);
      diskBackground(octx, "#fff");
      octx.save(); octx.beginPath(); octx.arc(W / 2, W / 2, W / 2 - 1, 0, 2 * Math.PI); octx.clip();
      if (st.kind !== "mean_value") { polygonPath(octx, st.polygon); octx.clip(); }
      octx.imageSmoothingEnabled = true; octx.drawImage(off, 0, 0, W, W); octx.restore();
      diskBackground(octx, null);
      drawPolygon(true);
      studio.framesRendered++; studio.ready = true;
      $("coords-info").textContent = `${st.kind.replace("_", " ")} coordinate of vertex ${j} on a ${side} x ${side} grid`;
    }
    function drawPolygon(fromPaint) {
      if (!fromPaint) { paint(); if (field) return; }
      polygonPath(octx, st.polygon); octx.lineWidth = 2.5 * dpr; octx.strokeStyle = st.error ? "#c0392b" : "#1f2430"; octx.stroke();
      handles(octx, st.polygon, "#1f2430", true, st.vertex);
      if (hover) { const c = toCanvas(hover); octx.beginPath(); octx.arc(c[0], c[1], 3 * dpr, 0, 2 * Math.PI); octx.fillStyle = "#000"; octx.fill(); }
    }
    function table(values) {
      const body = document.querySelector("#probe tbody"), n = st.polygon.length, rows = [];
      const cell = (kind, i) => { const v = values[kind]; return typeof v === "string" ? "—" : v[i] === null ? "NaN" : v[i].toFixed(4); };
      for (let i = 0; i < n; i++)
        rows.push(`<tr class="${i === st.vertex ? "sel" : ""}"><td>${i}</td>${KINDS.map((k) => `<td>${cell(k, i)}</td>`).join("")}</tr>`);
      body.innerHTML = rows.join("");
      studio.probe = values;
    }
    overlay.addEventListener("pointerdown", (e) => {
      if (studio.view !== "coords") return;
      const i = nearest(st.polygon, e); if (i < 0) return;
      st.vertex = i; $("coords-vertex").value = i; drag = i; overlay.setPointerCapture(e.pointerId); paint();
    });
    overlay.addEventListener("pointermove", (e) => {
      if (studio.view !== "coords") return;
      const u = fromEvent(e);
      if (drag !== null) { st.polygon[drag] = clampDisk(u); drawPolygon(); live.update(); }
      else if (u[0] ** 2 + u[1] ** 2 < 0.98) { hover = u; probe.update(); drawPolygon(); }
    });
    overlay.addEventListener("pointerup", () => { if (studio.view === "coords") drag = null; });
    $("coords-kind").onchange = (e) => { st.kind = e.target.value; note(); paint(); };
    $("coords-model").onchange = (e) => { st.model = e.target.value; live.update(); if (hover) probe.update(); };
    $("coords-vertex").onchange = (e) => { st.vertex = Math.max(0, Math.min(st.polygon.length - 1, Math.round(Number(e.target.value)))); paint(); };
    return {
      paint,
      async enter() { overlay.className = ""; live.update(); await live.done(); },
      resize: paint,
      set(s) {
        const poly = s.source || s.target || s.polygon;
        if (poly) st.polygon = poly.map((p) => [Number(p[0]), Number(p[1])]);
        if (s.kind) { st.kind = s.kind; $("coords-kind").value = s.kind; }
        if (s.model) { st.model = s.model; $("coords-model").value = s.model; }
        if (s.vertex !== undefined) { st.vertex = Number(s.vertex); $("coords-vertex").value = st.vertex; }
        if (s.point) { hover = s.point.map(Number); probe.update(); }
        live.update();
        return Promise.all([live.done(), probe.done()]).then(() => { note(); paint(); return coords.state(); });
      },
      state: () => ({ view: "coords", kind: st.kind, model: st.model, source: st.polygon.map((p) => p.slice()),
        target: st.polygon.map((p) => p.slice()), vertex: st.vertex, error: st.error, probe: studio.probe || null }),
      handle: (i) => toPage(st.polygon[i]),
    };
  })();

  const views = { deform, tiling, coords };

  // ------------------------------------------------------------------ start
  let info = null;
  async function show() {
    const name = (location.hash || "#deform").slice(1);
    const view = views[name] ? name : "deform";
    studio.ready = false; studio.view = view; clearMessage();
    document.querySelectorAll("nav a").forEach((a) => a.classList.toggle("active", a.dataset.view === view));
    document.querySelectorAll(".controls").forEach((c) => c.classList.toggle("active", c.dataset.for === view));
    $("gl").style.display = view === "deform" ? "" : "none";
    octx.clearRect(0, 0, overlay.width, overlay.height);
    try { await views[view].enter(info); } catch (e) { reportError(e); }
  }
  window.addEventListener("hashchange", show);
  window.addEventListener("resize", () => { layout(); views[studio.view].resize(); });
  layout();
  fetch("/api/info").then((r) => r.json()).then((j) => { info = j; return connect(); }).then(show).catch(reportError);
})();
