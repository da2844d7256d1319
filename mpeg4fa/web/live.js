// mpeg4fa web player, live mode: applies FAP frames as they arrive over the WebSocket of `mpeg4fa serve`.
// Each frame carries the weights of the page's morph targets (decoded by the server from the FAP values) and
// the Transform nodes' TRS; frames wait in a small jitter buffer and are drawn at the audio clock (WebAudio:
// every audio chunk is scheduled at base + t, and the face shows time ctx.currentTime - base), or at a wall
// clock when there is no sound.  Query options: ?size=N, ?unlit=1 (as the player), ?buffer=MS (jitter
// buffer, default 150), ?say=TEXT (say it on connect), ?play=NAME|1 (play a served stream on connect).
(function () {
  "use strict";
  const api = window.mpeg4faLive = { ready: false, connected: false, errors: [], frames: 0, drawn: 0,
                                     samples: [], arrivals: [], late: 0, messages: {}, request: null,
                                     history: [] };
  window.addEventListener("error", (e) => api.errors.push(String(e.message || e)));
  const lib = window.MPEG4FA_THREE, D = window.MPEG4FA_LIVE;
  if (!lib || !D) throw new Error("mpeg4fa live: three.bundle.js or live-data.js did not load");
  const { THREE, GLTFLoader, OrbitControls } = lib;
  const q = new URLSearchParams(location.search);
  const unlit = q.get("unlit") === "1";
  const fixed = parseInt(q.get("size") || "0", 10) || 0;
  const BUFFER = (parseFloat(q.get("buffer") || "150") || 150) / 1000;
  if (unlit) THREE.ColorManagement.enabled = false;

  const $ = (id) => document.getElementById(id);
  const canvas = $("face"), view = $("view"), info = $("info") || document.createElement("p");
  if (fixed) { document.body.classList.add("fixed"); view.style.width = view.style.height = fixed + "px"; }
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: !unlit, preserveDrawingBuffer: true });
  renderer.setPixelRatio(fixed ? 1 : Math.min(window.devicePixelRatio || 1, 2));
  if (unlit) renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
  const scene = new THREE.Scene();
  scene.background = new THREE.Color().setRGB(D.background[0], D.background[1], D.background[2], THREE.SRGBColorSpace);
  const cam = D.camera;
  const dist = Math.hypot(cam.position[0] - cam.target[0], cam.position[1] - cam.target[1], cam.position[2] - cam.target[2]);
  const camera = new THREE.PerspectiveCamera(cam.fov, 1, dist * 0.02, dist * 50);
  camera.up.set(cam.up[0], cam.up[1], cam.up[2]);
  camera.position.set(cam.position[0], cam.position[1], cam.position[2]);
  camera.lookAt(cam.target[0], cam.target[1], cam.target[2]);
  scene.add(camera);
  for (const [p, k] of [[[-1.0, 0.8, 1.2], 0.75], [[1.2, -0.2, 1.0], 0.35], [[0.2, 1.0, -1.5], 0.45]]) {
    const light = new THREE.DirectionalLight(0xffffff, k * Math.PI);
    light.position.set(p[0], p[1], p[2]);
    camera.add(light); camera.add(light.target);
  }
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  const controls = new OrbitControls(camera, canvas);
  controls.target.set(cam.target[0], cam.target[1], cam.target[2]);
  controls.update();

  // -- the clock: WebAudio's when the context runs, else the wall clock --------------------------------
  let ctx = null;
  try { ctx = new (window.AudioContext || window.webkitAudioContext)(); } catch (e) { ctx = null; }
  const wallNow = () => performance.now() / 1000;
  let useAudio = false, base = null, sources = [];
  const clockNow = () => (useAudio ? ctx.currentTime : wallNow());
  const mediaTime = () => (base === null ? -Infinity : clockNow() - base);
  function resetRequest(msg) {
    for (const s of sources) { try { s.stop(); } catch (e) { /* already stopped */ } }
    sources = []; queue.length = 0;
    useAudio = !!(msg && msg.audio && ctx && ctx.state === "running");
    base = msg && msg.source !== "channel" ? clockNow() + BUFFER : null;
    api.request = msg ? { id: msg.id, source: msg.source, audioClock: useAudio, ended: false } : null;
  }
  function playAudio(m) {
    if (!ctx || !useAudio || base === null) return;
    const s = atob(m.pcm), n = s.length >> 1, buf = ctx.createBuffer(1, Math.max(n, 1), m.rate);
    const ch = buf.getChannelData(0);
    for (let i = 0; i < n; i++) { let v = s.charCodeAt(2 * i) | (s.charCodeAt(2 * i + 1) << 8); if (v > 32767) v -= 65536; ch[i] = v / 32768; }
    const src = ctx.createBufferSource();
    src.buffer = buf; src.connect(ctx.destination);
    const when = base + m.t, now = ctx.currentTime;
    if (when >= now) src.start(when); else if (now - when < buf.duration) src.start(now, now - when); else return;
    sources.push(src);
    src.onended = () => { sources = sources.filter((x) => x !== src); };
  }

  // -- the face: morph-target names live_c{coord}_{j} -> the frame's weights ------------------------------
  const queue = [];              // the jitter buffer: frames not yet drawn, in time order
  let meshes = [], nodes = [], rest = [], last = null;
  function applyFrame(a, b, u) {
    for (const m of meshes) {
      const inf = m.mesh.morphTargetInfluences;
      for (const [k, ci, j] of m.map) {
        const wa = a.w[ci][j];
        inf[k] = b ? wa + (b.w[ci][j] - wa) * u : wa;
      }
    }
    for (let i = 0; i < nodes.length; i++) {
      const o = nodes[i]; if (!o) continue;
      const ta = a.tr[i], tb = b ? b.tr[i] : null;
      const L = (x) => (tb ? ta[x] + (tb[x] - ta[x]) * u : ta[x]);
      o.position.set(L(0), L(1), L(2));
      o.quaternion.set(ta[3], ta[4], ta[5], ta[6]);
      if (tb) o.quaternion.slerp(new THREE.Quaternion(tb[3], tb[4], tb[5], tb[6]), u);
      o.scale.set(L(7), L(8), L(9));
    }
  }
  function resize() {
    const w = fixed || view.clientWidth, h = fixed || view.clientHeight;
    if (canvas.width !== Math.round(w * renderer.getPixelRatio()) || canvas.height !== Math.round(h * renderer.getPixelRatio())) {
      renderer.setSize(w, h, !!fixed);
      camera.aspect = w / h; camera.updateProjectionMatrix();
    }
  }
  function frame() {
    requestAnimationFrame(frame);
    const t = mediaTime();
    while (queue.length > 1 && queue[1].t <= t) { last = queue.shift(); }
    if (queue.length && queue[0].t <= t) {
      const a = queue[0], b = queue[1];
      const u = b ? Math.min(Math.max((t - a.t) / (b.t - a.t), 0), 1) : 0;
      applyFrame(a, b, u);
      api.drawn++;
      if (api.samples.length < 5000) {
        const m = meshes.length ? meshes[0].mesh : null;
        api.samples.push({ t, frame: a.t, audio: useAudio, wall: wallNow(), received: api.history.length,
                           weights: m ? Array.from(m.morphTargetInfluences) : [] });
      }
      if (!b) { last = queue.shift(); }
    }
    resize();
    renderer.render(scene, camera);
  }
  function toLinear(c) { return c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4); }
  const loadGlb = (buf) => new GLTFLoader().parse(buf, "", (gltf) => {
    const root = gltf.scene;
    root.traverse((o) => {
      if (!o.isMesh) return;
      o.frustumCulled = false;
      const vc = !!o.geometry.attributes.color;
      if (vc) o.material.color.setRGB(1, 1, 1);
      if (!unlit) {
        o.material.color.convertSRGBToLinear();
        if (vc) { const a = o.geometry.attributes.color; for (let i = 0; i < a.array.length; i++) a.array[i] = toLinear(a.array[i]); a.needsUpdate = true; }
      }
      if (unlit) o.material = new THREE.MeshBasicMaterial({ color: o.material.color.clone(), side: THREE.DoubleSide, vertexColors: vc });
      const dict = o.morphTargetDictionary || {};
      const map = [];
      for (const [name, k] of Object.entries(dict)) {
        const m = /^live_c(\d+)_(\d+)$/.exec(name);
        if (!m) continue;
        const ci = D.coords.findIndex((c) => c.coord === +m[1]);
        if (ci >= 0) map.push([k, ci, +m[2]]);
      }
      if (map.length) meshes.push({ mesh: o, map });
    });
    meshes.sort((a, b) => b.map.length - a.map.length);
    nodes = D.transforms.map((n) => root.getObjectByName(THREE.PropertyBinding.sanitizeNodeName(n)) || null);
    rest = nodes.map((o) => (o ? [o.position.clone(), o.quaternion.clone(), o.scale.clone()] : null));
    scene.add(root);
    api.ready = true;
    api.morphTargets = meshes.length ? meshes[0].map.length : 0;
    info.textContent = `live: at most ${D.targets_max} morph targets per mesh \u00B7 ${D.fps} fps \u00B7 jitter buffer ${Math.round(BUFFER * 1000)} ms`;
    connect();
  }, (err) => { api.errors.push("GLB: " + (err && err.message || err)); console.error("mpeg4fa live: GLB", err); });
  fetch(D.glbFile).then((r) => r.arrayBuffer()).then(loadGlb)
    .catch((e) => { api.errors.push("GLB fetch: " + e); console.error("mpeg4fa live: GLB fetch", e); });

  // -- the WebSocket -------------------------------------------------------------------------------------
  let ws = null;
  function send(msg) { if (ws && ws.readyState === 1) { if (ctx && ctx.state !== "running") ctx.resume(); ws.send(JSON.stringify(msg)); } }
  function connect() {
    ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + D.ws);
    ws.onopen = () => { api.connected = true; };
    ws.onclose = () => { api.connected = false; };
    ws.onmessage = (ev) => {
      const m = JSON.parse(ev.data);
      api.messages[m.type] = (api.messages[m.type] || 0) + 1;
      if (m.type === "hello") {
        api.hello = m;
        const sel = $("stream");
        if (sel && !m.streams.length) { sel.hidden = true; if ($("play")) $("play").hidden = true; }
        if (sel) for (const s of m.streams) { const o = document.createElement("option"); o.value = o.textContent = s; sel.appendChild(o); }
        if (q.get("say")) send({ type: "say", text: q.get("say") });
        else if (q.get("play")) send({ type: "play", stream: q.get("play") === "1" ? undefined : q.get("play") });
        else if (q.get("channel")) send({ type: "subscribe", channel: q.get("channel") });
        if (api.onhello) api.onhello(m);
      } else if (m.type === "start") {
        resetRequest(m);
      } else if (api.request && m.id !== api.request.id && m.id !== 0) {
        return;                                     // the rest of a stopped request
      } else if (m.type === "frame") {
        api.frames++;
        if (api.history.length < 3000) api.history.push(m);
        if (base === null) base = clockNow() + BUFFER - m.t;     // a channel: its first frame sets the clock
        const arrive = clockNow() - base;
        if (api.arrivals.length < 20000) api.arrivals.push(m.t - arrive);   // how early it came (s)
        if (m.t < mediaTime()) api.late++;
        if (queue.length && m.t < queue[queue.length - 1].t) { queue.push(m); queue.sort((x, y) => x.t - y.t); }
        else queue.push(m);
      } else if (m.type === "audio") {
        playAudio(m);
      } else if (m.type === "end") {
        if (api.request) api.request.ended = true;
        if (api.onend) api.onend(m);
      } else if (m.type === "error") {
        info.textContent = "server: " + m.message;
        if (api.onerror) api.onerror(m);
      }
      if (api.onmessage) api.onmessage(m);
    };
  }
  api.send = send;
  // draw one frame now (tests, stills): a received frame, or null for the neutral face
  api.show = (m) => {
    if (m) applyFrame(m, null, 0);
    else {
      for (const x of meshes) x.mesh.morphTargetInfluences.fill(0);
      nodes.forEach((o, i) => { if (o) { o.position.copy(rest[i][0]); o.quaternion.copy(rest[i][1]); o.scale.copy(rest[i][2]); } });
    }
    resize(); renderer.render(scene, camera); return true;
  };
  api.say = (text) => send({ type: "say", text });
  api.ask = (text) => send({ type: "ask", text });
  api.play = (stream) => send({ type: "play", stream });
  api.stop = () => send({ type: "stop" });
  api.state = () => ({ t: mediaTime(), queued: queue.length, frames: api.frames, drawn: api.drawn, late: api.late,
                       audioClock: useAudio, audioState: ctx ? ctx.state : null, request: api.request });
  const form = $("sayform");
  if (form) form.addEventListener("submit", (e) => { e.preventDefault(); const t = $("text"); if (t && t.value.trim()) api.say(t.value); });
  const playBtn = $("play");
  if (playBtn) playBtn.addEventListener("click", () => { const sel = $("stream"); api.play(sel && sel.value ? sel.value : undefined); });
  requestAnimationFrame(frame);
})();
