// The Parallax live view: draws the team's state streamed by parallax-view over a WebSocket
// (message schema: docs/viewer.md). Renders only when something changed (a message or the
// mouse), so an idle page costs nothing. window.parallaxViewer holds counters for tests.
(function () {
  'use strict';
  const ROBOT_COLOURS = [0x2b7bd8, 0xd83b2b, 0x7b2bd8, 0x2bb8d8, 0xd8a72b, 0x5a8f29];
  const HUMAN_COLOUR = 0xc0307a;
  const TRUE_COLOUR = 0x9aa0a6;
  const OWN_LANDMARK = new THREE.Color(0xe07b00);
  const COOP_LANDMARK = new THREE.Color(0x12a150);

  const stats = {
    messages: 0, last_seq: -1, run: 'connecting', connected: false, connections: 0,
    agents: [], landmarks: 0, objects: 0, renders: 0, ignored: 0,
  };
  window.parallaxViewer = stats;

  // ---- scene ----
  const container = document.getElementById('scene');
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xffffff, 1);
  container.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(50, 1, 0.05, 500);
  camera.up.set(0, 0, 1);  // the world is z-up
  camera.position.set(-6, -6, 5);
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.target.set(0, 0, 0.5);
  controls.update();
  let userMoved = false;
  controls.addEventListener('start', function () { userMoved = true; });
  controls.addEventListener('change', requestRender);

  const grid = new THREE.GridHelper(20, 40, 0xb0b4ba, 0xdde0e4);
  grid.rotation.x = Math.PI / 2;  // GridHelper lies in x-z; the floor is x-y
  scene.add(grid);
  scene.add(new THREE.AxesHelper(0.5));

  let renderPending = false;
  function requestRender() {
    if (renderPending) return;
    renderPending = true;
    window.requestAnimationFrame(function () {
      renderPending = false;
      renderer.render(scene, camera);
      stats.renders += 1;
    });
  }
  function resize() {
    const w = container.clientWidth, h = container.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    requestRender();
  }
  window.addEventListener('resize', resize);
  resize();

  // ---- one set of objects per agent ----
  const drawn = new Map();  // agent id -> {group, path, truePath, landmarks, frustum}
  function lineOf(points, colour, dashed) {
    const g = new THREE.BufferGeometry();
    const a = new Float32Array(points.length * 3);
    points.forEach(function (p, i) { a[3 * i] = p[0]; a[3 * i + 1] = p[1]; a[3 * i + 2] = p[2]; });
    g.setAttribute('position', new THREE.BufferAttribute(a, 3));
    const m = dashed ? new THREE.LineDashedMaterial({ color: colour, dashSize: 0.08, gapSize: 0.05 })
                     : new THREE.LineBasicMaterial({ color: colour });
    const line = new THREE.Line(g, m);
    if (dashed) line.computeLineDistances();
    return line;
  }
  function pointsOf(landmarks) {
    const g = new THREE.BufferGeometry();
    const pos = new Float32Array(landmarks.length * 3), col = new Float32Array(landmarks.length * 3);
    landmarks.forEach(function (l, i) {
      pos[3 * i] = l[0]; pos[3 * i + 1] = l[1]; pos[3 * i + 2] = l[2];
      const c = l[3] ? COOP_LANDMARK : OWN_LANDMARK;
      col[3 * i] = c.r; col[3 * i + 1] = c.g; col[3 * i + 2] = c.b;
    });
    g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    g.setAttribute('color', new THREE.BufferAttribute(col, 3));
    return new THREE.Points(g, new THREE.PointsMaterial({ size: 0.09, vertexColors: THREE.VertexColors }));
  }
  // The camera's viewing pyramid at `pose` ({p, q=[w,x,y,z]}, T_w_c; camera x right, y down, z ahead).
  function frustumOf(pose, cam, depth, colour) {
    const w = cam ? cam.width : 640, h = cam ? cam.height : 480;
    const fx = cam ? cam.fx : 500, fy = cam ? cam.fy : 500;
    const cx = cam ? cam.cx : w / 2, cy = cam ? cam.cy : h / 2;
    const q = new THREE.Quaternion(pose.q[1], pose.q[2], pose.q[3], pose.q[0]);
    const o = new THREE.Vector3(pose.p[0], pose.p[1], pose.p[2]);
    const corners = [[0, 0], [w, 0], [w, h], [0, h]].map(function (uv) {
      return new THREE.Vector3((uv[0] - cx) / fx * depth, (uv[1] - cy) / fy * depth, depth).applyQuaternion(q).add(o);
    });
    const up = new THREE.Vector3(0, -cy / fy * depth * 1.35, depth).applyQuaternion(q).add(o);  // marks image up
    const seg = [];
    corners.forEach(function (c, i) { seg.push(o, c, c, corners[(i + 1) % 4]); });
    seg.push(corners[0], up, up, corners[1]);
    const g = new THREE.BufferGeometry().setFromPoints(seg);
    return new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: colour }));
  }
  function replace(entry, key, object) {
    if (entry[key]) {
      entry.group.remove(entry[key]);
      entry[key].geometry.dispose();
      entry[key].material.dispose();
    }
    entry[key] = object;
    if (object) entry.group.add(object);
  }
  function colourOf(agent, robotIndex) {
    return agent.role === 'human' ? HUMAN_COLOUR : ROBOT_COLOURS[robotIndex % ROBOT_COLOURS.length];
  }

  // ---- status table ----
  function cell(row, text, cls) {
    const td = document.createElement('td');
    td.textContent = text;
    if (cls) td.className = cls;
    row.appendChild(td);
    return td;
  }
  function updateTable(msg) {
    const body = document.querySelector('#agents tbody');
    while (body.firstChild) body.removeChild(body.firstChild);
    let rejected = 0;
    msg.agents.forEach(function (a, i) {
      const tr = document.createElement('tr');
      tr.dataset.agent = a.name;
      if (!a.alive) tr.className = 'gone';
      const name = cell(tr, '');
      const sw = document.createElement('span');
      sw.className = 'swatch';
      sw.style.background = a.role === 'initializer' ? 'transparent'
        : '#' + colourOf(a, a.robot_index).toString(16).padStart(6, '0');
      name.appendChild(sw);
      name.appendChild(document.createTextNode(a.name));
      cell(tr, a.state, 'text');
      cell(tr, a.alive ? 'alive' : 'gone', 'text');
      cell(tr, a.frames);
      cell(tr, a.features);
      cell(tr, a.keyframes);
      cell(tr, a.updates);
      cell(tr, a.role === 'robot' ? a.landmarks.length + ' (' + a.landmarks_cooperative + ')' : '–');
      cell(tr, a.rejected);
      rejected += a.rejected;
      body.appendChild(tr);
    });
    document.getElementById('rejected').textContent =
      'rejected messages: agents ' + rejected + ', viewer ' + msg.viewer.rejected;
    document.getElementById('domain').textContent = 'DDS domain ' + msg.domain + ' · ' + msg.agents.length + ' agents';
  }

  function showRun() {
    const el = document.getElementById('run-state');
    el.dataset.run = stats.run;
    el.textContent = stats.run;
    const conn = document.getElementById('connection');
    if (stats.connected) conn.textContent = '';
    else if (stats.run === 'ended') conn.textContent = 'viewer stopped (reload to follow a new run)';
    else conn.textContent = 'viewer disconnected, reconnecting…';
  }

  // ---- messages ----
  function fitView(msg) {
    if (userMoved) return;
    const box = new THREE.Box3();
    msg.agents.forEach(function (a) {
      a.path.concat(a.true_path).forEach(function (p) { box.expandByPoint(new THREE.Vector3(p[0], p[1], p[2])); });
      a.landmarks.forEach(function (l) { box.expandByPoint(new THREE.Vector3(l[0], l[1], l[2])); });
    });
    if (box.isEmpty()) return;
    const c = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3()).length();
    const d = Math.max(size, 2);
    controls.target.copy(c);
    camera.position.set(c.x - 0.55 * d, c.y - 0.75 * d, c.z + 0.6 * d);
    controls.update();
  }
  function onState(msg) {
    stats.messages += 1;
    stats.last_seq = msg.seq;
    stats.run = msg.run;
    let robotIndex = 0, landmarks = 0;
    const seen = new Set();
    msg.agents.forEach(function (a) {
      a.robot_index = a.role === 'robot' ? robotIndex++ : 0;
      seen.add(a.id);
      if (a.role === 'initializer') return;
      let e = drawn.get(a.id);
      if (!e) {
        e = { group: new THREE.Group() };
        scene.add(e.group);
        drawn.set(a.id, e);
      }
      const colour = colourOf(a, a.robot_index);
      replace(e, 'path', a.path.length > 1 ? lineOf(a.path, colour, false) : null);
      replace(e, 'truePath', a.true_path.length > 1 ? lineOf(a.true_path, TRUE_COLOUR, true) : null);
      replace(e, 'landmarks', a.landmarks.length ? pointsOf(a.landmarks) : null);
      replace(e, 'frustum', a.pose ? frustumOf(a.pose, a.camera, a.role === 'human' ? 0.5 : 0.3, colour) : null);
      e.group.visible = true;
      landmarks += a.landmarks.length;
    });
    drawn.forEach(function (e, id) { if (!seen.has(id)) e.group.visible = false; });
    stats.agents = msg.agents.map(function (a) { return { name: a.name, role: a.role, state: a.state, alive: a.alive }; });
    stats.landmarks = landmarks;
    stats.objects = 0;
    drawn.forEach(function (e) { e.group.children.forEach(function () { stats.objects += 1; }); });
    updateTable(msg);
    showRun();
    fitView(msg);
    requestRender();
  }

  function connect() {
    const ws = new WebSocket('ws://' + window.location.host + '/ws');
    ws.onopen = function () {
      stats.connected = true;
      stats.connections += 1;
      showRun();
    };
    ws.onmessage = function (ev) {
      let msg;
      try { msg = JSON.parse(ev.data); } catch (e) { stats.ignored += 1; return; }
      if (!msg || msg.type !== 'state' || !Array.isArray(msg.agents)) { stats.ignored += 1; return; }
      onState(msg);
    };
    ws.onclose = function () {
      const was = stats.connected;
      stats.connected = false;
      showRun();
      // A viewer restarted mid-run is found again; once the run ended, the page keeps its last
      // state and stops knocking (each refused attempt is a browser console error).
      if (stats.run !== 'ended' || !was) window.setTimeout(connect, 1000);
    };
  }
  showRun();
  connect();
}());
