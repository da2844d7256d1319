// mpeg4fa web player: plays face.glb (embedded in face-data.js) locked to the audio element's clock.
// Classic script (no modules, no fetch): the page also runs from file://.  Query options: ?size=N fixes the
// canvas to N x N CSS pixels at pixel ratio 1, ?unlit=1 draws unlit mesh colours (screenshot tests),
// ?autoplay=1 starts playing when loaded.
(function () {
  "use strict";
  const api = window.mpeg4faPlayer = { ready: false, errors: [], samples: [], time: 0, playing: false };
  window.addEventListener("error", (e) => api.errors.push(String(e.message || e)));
  const lib = window.MPEG4FA_THREE, D = window.MPEG4FA_PLAYER;
  if (!lib || !D) throw new Error("mpeg4fa player: three.bundle.js or face-data.js did not load");
  const { THREE, GLTFLoader, OrbitControls } = lib;
  const q = new URLSearchParams(location.search);
  const unlit = q.get("unlit") === "1";
  const srgb = D.srgbColors !== false;   // mpeg4fa's GLBs carry VRML display colours; others glTF linear ones
  const fixed = parseInt(q.get("size") || "0", 10) || 0;
  if (unlit) THREE.ColorManagement.enabled = false;   // mesh colours drawn as stored, like mpeg4fa render

  const $ = (id) => document.getElementById(id);
  const canvas = $("face"), view = $("view"), panel = $("curves"), playBtn = $("play"), scrub = $("scrub");
  const clockEl = $("clock"), info = $("info");
  if (fixed) {
    document.body.classList.add("fixed");
    view.style.width = view.style.height = fixed + "px";
  }
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: !unlit, preserveDrawingBuffer: true });
  renderer.setPixelRatio(fixed ? 1 : Math.min(window.devicePixelRatio || 1, 2));
  if (unlit) renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
  const scene = new THREE.Scene();
  scene.background = new THREE.Color().setRGB(D.background[0], D.background[1], D.background[2],
                                               THREE.SRGBColorSpace);
  // the initial camera: the one mpeg4fa's renderer frames, or (a GLB given as it is) framed on its bounds
  let cam = D.camera || { position: [0, 0, 1], target: [0, 0, 0], up: [0, 1, 0], fov: 30 };
  const dist = Math.hypot(cam.position[0] - cam.target[0], cam.position[1] - cam.target[1],
                          cam.position[2] - cam.target[2]);
  const camera = new THREE.PerspectiveCamera(cam.fov, 1, dist * 0.02, dist * 50);
  function placeCamera(c, d) {
    camera.near = d * 0.02; camera.far = d * 50; camera.fov = c.fov;
    camera.up.set(c.up[0], c.up[1], c.up[2]);
    camera.position.set(c.position[0], c.position[1], c.position[2]);
    camera.lookAt(c.target[0], c.target[1], c.target[2]);
    camera.updateProjectionMatrix();
  }
  placeCamera(cam, dist);
  scene.add(camera);
  // camera lights as in mpeg4fa's renderer (key upper left, fill lower right, rim behind), plus ambient
  for (const [p, k] of [[[-1.0, 0.8, 1.2], 0.75], [[1.2, -0.2, 1.0], 0.35], [[0.2, 1.0, -1.5], 0.45]]) {
    const light = new THREE.DirectionalLight(0xffffff, k * Math.PI);
    light.position.set(p[0], p[1], p[2]);
    camera.add(light);
    camera.add(light.target);   // light.target at the camera's origin: the light shines along -p
  }
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  const controls = new OrbitControls(camera, canvas);
  controls.target.set(cam.target[0], cam.target[1], cam.target[2]);
  controls.enableDamping = false;
  controls.update();

  // -- clock: the audio element's currentTime, or a wall clock when there is no sound -------------------
  const total = Math.max(D.duration, D.audioDuration || 0);
  let audio = null;
  if (D.audio) {
    audio = document.createElement("audio");
    audio.id = "sound";
    audio.preload = "auto";
    audio.src = D.audio;
    document.body.appendChild(audio);
    audio.addEventListener("ended", () => setPlaying(false));
  }
  const wall = { offset: 0, start: 0, playing: false };
  let held = 0;                  // the time shown while paused (the last seek), exactly as asked
  const wallTime = () => Math.min(wall.offset + (performance.now() - wall.start) / 1000, total);
  function now() {
    if (!api.playing) return held;
    if (audio) return audio.currentTime;
    const t = wallTime();
    if (t >= total) setPlaying(false);
    return t;
  }
  function setPlaying(on) {
    if (on === api.playing) return;
    if (on) {
      if (held >= total - 1e-3) seekTo(0);
      if (audio) {
        audio.currentTime = held;
        const p = audio.play();
        if (p && p.catch) p.catch(() => { api.playing = false; playBtn.textContent = "\u25B6"; held = audio.currentTime;
                                          info.textContent = "press play to start the sound"; });
      } else {
        wall.offset = held; wall.start = performance.now();
      }
    } else {
      held = audio ? audio.currentTime : wallTime();
      if (audio) audio.pause();
    }
    api.playing = on;
    playBtn.textContent = on ? "\u275A\u275A" : "\u25B6";
    playBtn.setAttribute("aria-label", on ? "pause" : "play");
  }
  function seekTo(t) {
    t = Math.min(Math.max(t, 0), total);
    held = t;
    if (audio) audio.currentTime = t;
    if (!audio) { wall.offset = t; wall.start = performance.now(); }
  }

  // -- FAP curves panel ---------------------------------------------------------------------------------
  const COLORS = ["#60a5fa", "#f87171", "#34d399", "#fbbf24", "#a78bfa", "#f472b6", "#22d3ee", "#fb923c",
                  "#a3e635", "#e879f9"];
  let cache = null;
  function drawCurves(t) {
    const dpr = fixed ? 1 : Math.min(window.devicePixelRatio || 1, 2);
    const w = Math.max(1, Math.round(panel.clientWidth * dpr)), h = Math.max(1, Math.round(panel.clientHeight * dpr));
    const ctx = panel.getContext("2d");
    if (!cache || cache.width !== w || cache.height !== h) {
      panel.width = w; panel.height = h;
      cache = document.createElement("canvas");
      cache.width = w; cache.height = h;
      const c = cache.getContext("2d");
      const C = D.curves, n = D.frames, x = (i) => (i / D.fps) / total * w, y = (v) => h * (0.5 - 0.42 * v);
      c.strokeStyle = "#333a44"; c.lineWidth = 1;
      c.beginPath(); c.moveTo(0, y(0)); c.lineTo(w, y(0)); c.stroke();
      c.font = `${11 * dpr}px system-ui, sans-serif`;
      const legend = Math.max(0, ...D.curves.names.map((nm, k) => c.measureText(`${nm} (\u00B1${+C.scale[k].toPrecision(3)})`).width));
      C.values.forEach((vals, k) => {
        c.strokeStyle = COLORS[k % COLORS.length]; c.lineWidth = 1.5 * dpr;
        c.beginPath();
        for (let i = 0; i < n; i++) { const X = x(i), Y = y(vals[i]); if (i) c.lineTo(X, Y); else c.moveTo(X, Y); }
        c.stroke();
      });
      c.fillStyle = "rgba(21, 24, 29, 0.85)";
      if (C.names.length) c.fillRect(2 * dpr, 2 * dpr, legend + 10 * dpr, (6 + 13 * C.names.length) * dpr);
      C.names.forEach((nm, k) => {
        c.fillStyle = COLORS[k % COLORS.length];
        c.fillText(`${nm} (\u00B1${+C.scale[k].toPrecision(3)})`, 6 * dpr, (14 + 13 * k) * dpr);
      });
    }
    ctx.clearRect(0, 0, w, h);
    ctx.drawImage(cache, 0, 0);
    const px = t / total * w;
    ctx.strokeStyle = "#ffffff"; ctx.lineWidth = 1.5 * dpr;
    ctx.beginPath(); ctx.moveTo(px, 0); ctx.lineTo(px, h); ctx.stroke();
  }
  let dragging = false;
  const panelSeek = (e) => { const r = panel.getBoundingClientRect(); seekTo((e.clientX - r.left) / r.width * total); };
  panel.addEventListener("pointerdown", (e) => { dragging = true; panelSeek(e); });
  window.addEventListener("pointerup", () => { dragging = false; });
  panel.addEventListener("pointermove", (e) => { if (dragging) panelSeek(e); });
  scrub.max = String(total);
  scrub.step = String(1 / D.fps / 4);
  scrub.addEventListener("input", () => seekTo(parseFloat(scrub.value)));
  playBtn.addEventListener("click", () => setPlaying(!api.playing));
  window.addEventListener("keydown", (e) => { if (e.code === "Space") { e.preventDefault(); setPlaying(!api.playing); } });

  // -- the face -----------------------------------------------------------------------------------------
  let mixer = null, actions = [], morphMesh = null;
  function resize() {
    const w = fixed || view.clientWidth, h = fixed || view.clientHeight;
    if (canvas.width !== Math.round(w * renderer.getPixelRatio()) || canvas.height !== Math.round(h * renderer.getPixelRatio())) {
      renderer.setSize(w, h, !fixed ? false : true);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    }
  }
  function show(t) {
    if (mixer) {
      for (const a of actions) { a.paused = false; a.enabled = true; a.time = Math.min(t, a.getClip().duration); }
      mixer.time = t;
      mixer.update(0);
    }
    resize();
    renderer.render(scene, camera);
    api.time = t;
  }
  let dirty = true;              // something other than the time changed (camera, size, a model loaded)
  controls.addEventListener("change", () => { dirty = true; });
  window.addEventListener("resize", () => { dirty = true; cache = null; });
  function frame() {
    requestAnimationFrame(frame);
    const t = now();
    if (!api.playing && !dirty && t === api.time) return;      // paused and nothing new: draw nothing
    dirty = false;
    show(t);
    if (api.playing && audio && api.samples.length < 5000) {   // what was drawn, against the audio clock
      api.samples.push({ wall: performance.now() / 1000, audio: audio.currentTime, mixer: actions.length ? actions[0].time : t,
                         mesh: morphMesh ? morphMesh.name : null,
                         weights: morphMesh ? Array.from(morphMesh.morphTargetInfluences) : [] });
    }
    drawCurves(t);
    if (document.activeElement !== scrub) scrub.value = String(t);
    clockEl.textContent = `${t.toFixed(2)} / ${total.toFixed(2)} s`;
  }
  function toLinear(c) { return c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4); }
  function decode(b64) {
    const s = atob(b64), out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out.buffer;
  }
  new GLTFLoader().parse(decode(D.glb), "", (gltf) => {
    const root = gltf.scene;
    root.traverse((o) => {
      if (!o.isMesh) return;
      const n = o.morphTargetInfluences ? o.morphTargetInfluences.length : 0;
      if (n && (!morphMesh || n > morphMesh.morphTargetInfluences.length)) morphMesh = o;
      o.frustumCulled = false;                   // morphs move vertices outside the neutral bounds
      const vc = !!o.geometry.attributes.color;
      // vertex colours alone give the colour, as in mpeg4fa's renderer (glTF would multiply them with the
      // material's base colour, which the exporter sets to the Shape's colour)
      if (vc && srgb) o.material.color.setRGB(1, 1, 1);
      if (!unlit && srgb) {              // VRML colours are display (sRGB) values; glTF reads them as linear
        o.material.color.convertSRGBToLinear();
        if (vc) {
          const a = o.geometry.attributes.color;
          for (let i = 0; i < a.array.length; i++) a.array[i] = toLinear(a.array[i]);
          a.needsUpdate = true;
        }
      }
      if (unlit) o.material = new THREE.MeshBasicMaterial({ color: o.material.color.clone(), side: THREE.DoubleSide,
                                                            vertexColors: vc });
    });
    scene.add(root);
    if (!D.camera) {                              // frame the model's bounds, front view
      const box = new THREE.Box3().setFromObject(root), c = box.getCenter(new THREE.Vector3());
      const r = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 1e-6), d = r / Math.sin(Math.PI / 12);
      cam = { position: [c.x, c.y, c.z + d], target: [c.x, c.y, c.z], up: [0, 1, 0], fov: 30 };
      placeCamera(cam, d);
      controls.target.set(c.x, c.y, c.z);
      controls.update();
    }
    dirty = true;
    mixer = new THREE.AnimationMixer(root);
    actions = gltf.animations.map((clip) => {
      const a = mixer.clipAction(clip);
      a.setLoop(THREE.LoopOnce, 1);
      a.clampWhenFinished = true;
      a.play();
      return a;
    });
    const p = D.profile;
    const form = p ? `web profile: at most ${p.targets_max} morph targets per mesh (limit ${p.max_targets}), ` +
                     `error \u2264 ${p.error_max_mm.toPrecision(2)} mm`
                   : (D.rig ? `${D.rig} rig: ${D.targets} morph targets` : `GLB as given: ${D.targets} morph targets`);
    info.textContent = `${D.frames} frames at ${D.fps} fps \u00B7 ${form} \u00B7 three.js ${D.three}` +
      (audio ? "" : " \u00B7 no sound");
    api.ready = true;
    api.morphTargets = morphMesh ? morphMesh.morphTargetInfluences.length : 0;
    if (q.get("autoplay") === "1") setPlaying(true);
  }, (err) => { api.errors.push("GLB: " + (err && err.message || err)); console.error("mpeg4fa player: GLB", err); });

  // -- the page's API (tests, embedding) -----------------------------------------------------------------
  api.play = () => setPlaying(true);
  api.pause = () => setPlaying(false);
  api.seek = (t) => { seekTo(t); show(held); return held; };
  api.showAt = (t) => { setPlaying(false); seekTo(t); show(held); return held; };
  api.weights = () => (morphMesh ? Array.from(morphMesh.morphTargetInfluences) : []);   // of the largest mesh
  api.state = () => ({ time: now(), drawn: api.time, playing: api.playing, audio: audio ? audio.currentTime : null,
                       mixer: actions.length ? actions[0].time : null, total, ready: api.ready });
  requestAnimationFrame(frame);
})();
