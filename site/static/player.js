/* 3D player of a reconstructed motion: skeleton (segment origins joined to their parents),
 * observed markers and objects, from window.MOTIONDB_MOTION (positions in integer mm, lab
 * frame, z up). Drawn with three.js (window.THREE); if WebGL is unavailable, a flat 2D
 * projection is drawn instead. Play/pause/scrub; a video, when present, drives the clock
 * (t_video = t_c3d + sync_offset_s). State is exposed as window.MotionPlayer for tests. */
(function () {
  "use strict";
  var data = window.MOTIONDB_MOTION;
  var canvas = document.getElementById("player-canvas");
  if (!data || !canvas) return;
  var playButton = document.getElementById("player-play");
  var scrub = document.getElementById("player-scrub");
  var timeBox = document.getElementById("player-time");
  var video = document.querySelector(".player-video");
  var offset = video ? parseFloat(video.getAttribute("data-sync-offset-s")) || 0 : 0;
  var frames = data.frames, rate = data.rate_hz;
  var state = { frame: 0, playing: false, draws: 0, renderer: "none" };
  window.MotionPlayer = state;
  scrub.max = String(Math.max(0, frames - 1));

  /* Centre of the first subject's first complete frame (or of the markers): camera target. */
  function centre() {
    var sources = data.subjects.map(function (s) { return s.xyz_mm; });
    if (data.markers) sources.push(data.markers.xyz_mm);
    var sum = [0, 0, 0], n = 0;
    sources.forEach(function (xyz) {
      for (var i = 0; i + 2 < xyz.length; i += 3) {
        if (xyz[i] === null) continue;
        sum[0] += xyz[i]; sum[1] += xyz[i + 1]; sum[2] += xyz[i + 2]; n++;
      }
    });
    return n ? sum.map(function (v) { return v / n / 1000; }) : [0, 0, 1];
  }
  var target = centre();

  function point(xyz, index) {
    var x = xyz[3 * index];
    return x === null ? null : [x / 1000, xyz[3 * index + 1] / 1000, xyz[3 * index + 2] / 1000];
  }

  /* Per frame: list of [a, b] line segments and list of marker points, in metres. */
  function geometry(frame) {
    var lines = [], markers = [], objects = [];
    data.subjects.forEach(function (s) {
      var n = s.segments.length, base = frame * n;
      s.bones.forEach(function (bone) {
        var a = point(s.xyz_mm, base + bone[0]), b = point(s.xyz_mm, base + bone[1]);
        if (a && b) lines.push([a, b]);
      });
    });
    if (data.markers) {
      var k = data.markers.labels.length;
      for (var i = 0; i < k; i++) {
        var p = point(data.markers.xyz_mm, frame * k + i);
        if (p) markers.push(p);
      }
    }
    data.objects.forEach(function (o) {
      var pts = [];
      for (var j = 0; j < o.points; j++) {
        var q = point(o.xyz_mm, frame * o.points + j);
        if (q) pts.push(q);
      }
      for (var m = 0; m + 1 < pts.length; m++) objects.push([pts[m], pts[m + 1]]);
      if (pts.length > 2) objects.push([pts[pts.length - 1], pts[0]]);
    });
    return { lines: lines, markers: markers, objects: objects };
  }

  var yaw = -0.6, pitch = 0.35, distance = 4.5;
  var draw = webgl() || flat();

  function webgl() {
    if (!window.THREE) return null;
    var THREE = window.THREE, renderer;
    try {
      renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: true, preserveDrawingBuffer: true });
    } catch (e) {
      return null;
    }
    state.renderer = "webgl";
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    var scene = new THREE.Scene();
    scene.background = new THREE.Color(0xf4f6f8);
    var camera = new THREE.PerspectiveCamera(45, canvas.width / canvas.height, 0.05, 100);
    camera.up.set(0, 0, 1);
    var grid = new THREE.GridHelper(10, 20, 0x999999, 0xdddddd);
    grid.rotation.x = Math.PI / 2;
    scene.add(grid);
    function layer(kind, colour, size) {
      var geom = new THREE.BufferGeometry();
      geom.setAttribute("position", new THREE.Float32BufferAttribute([], 3));
      var object = kind === "points"
        ? new THREE.Points(geom, new THREE.PointsMaterial({ color: colour, size: size, sizeAttenuation: true }))
        : new THREE.LineSegments(geom, new THREE.LineBasicMaterial({ color: colour }));
      scene.add(object);
      return geom;
    }
    var bones = layer("lines", 0x1f4e79), objectLines = layer("lines", 0xb35900), markerPoints = layer("points", 0xd62728, 0.02);
    function fill(geom, pairs, flatPoints) {
      var values = [];
      if (flatPoints) pairs.forEach(function (p) { values.push(p[0], p[1], p[2]); });
      else pairs.forEach(function (l) { values.push(l[0][0], l[0][1], l[0][2], l[1][0], l[1][1], l[1][2]); });
      geom.setAttribute("position", new THREE.Float32BufferAttribute(values, 3));
      geom.computeBoundingSphere();
    }
    return function (frame) {
      var g = geometry(frame);
      fill(bones, g.lines, false);
      fill(objectLines, g.objects, false);
      fill(markerPoints, g.markers, true);
      camera.position.set(target[0] + distance * Math.cos(pitch) * Math.cos(yaw),
        target[1] + distance * Math.cos(pitch) * Math.sin(yaw), target[2] + distance * Math.sin(pitch));
      camera.lookAt(target[0], target[1], target[2]);
      renderer.render(scene, camera);
    };
  }

  function flat() {
    var context = canvas.getContext("2d");
    state.renderer = "2d";
    return function (frame) {
      var g = geometry(frame), w = canvas.width, h = canvas.height, s = h / 2.6;
      function project(p) {
        var dx = p[0] - target[0], dy = p[1] - target[1];
        var u = -Math.sin(yaw) * dx + Math.cos(yaw) * dy;
        return [w / 2 + s * u, h * 0.9 - s * p[2]];
      }
      context.fillStyle = "#f4f6f8";
      context.fillRect(0, 0, w, h);
      [[g.lines, "#1f4e79"], [g.objects, "#b35900"]].forEach(function (layer) {
        context.strokeStyle = layer[1];
        context.beginPath();
        layer[0].forEach(function (l) {
          var a = project(l[0]), b = project(l[1]);
          context.moveTo(a[0], a[1]);
          context.lineTo(b[0], b[1]);
        });
        context.stroke();
      });
      context.fillStyle = "#d62728";
      g.markers.forEach(function (p) { var a = project(p); context.fillRect(a[0] - 1.5, a[1] - 1.5, 3, 3); });
    };
  }

  function show(frame) {
    state.frame = Math.max(0, Math.min(frames - 1, frame));
    scrub.value = String(state.frame);
    timeBox.textContent = (state.frame / rate).toFixed(2) + " s";
    draw(state.frame);
    state.draws++;
  }

  var startClock = 0, startFrame = 0;
  function tick(now) {
    if (!state.playing) return;
    var frame;
    if (video && !video.paused) frame = Math.round((video.currentTime - offset) * rate);
    else frame = startFrame + Math.round((now - startClock) / 1000 * rate);
    if (frame >= frames) {
      frame = frames - 1;
      pause();
    }
    show(frame);
    if (state.playing) window.requestAnimationFrame(tick);
  }
  function play() {
    if (state.frame >= frames - 1) show(0);
    state.playing = true;
    playButton.textContent = "Pause";
    startClock = performance.now();
    startFrame = state.frame;
    if (video) {
      video.currentTime = Math.max(0, state.frame / rate + offset);
      var started = video.play();
      if (started && started.catch) started.catch(function () { /* clock falls back to time */ });
    }
    window.requestAnimationFrame(tick);
  }
  function pause() {
    state.playing = false;
    playButton.textContent = "Play";
    if (video) video.pause();
  }
  playButton.addEventListener("click", function () { if (state.playing) pause(); else play(); });
  scrub.addEventListener("input", function () {
    show(parseInt(scrub.value, 10));
    startFrame = state.frame;
    startClock = performance.now();
    if (video) video.currentTime = Math.max(0, state.frame / rate + offset);
  });
  var dragging = null;
  canvas.addEventListener("pointerdown", function (e) { dragging = [e.clientX, e.clientY]; });
  window.addEventListener("pointerup", function () { dragging = null; });
  canvas.addEventListener("pointermove", function (e) {
    if (!dragging) return;
    yaw -= (e.clientX - dragging[0]) * 0.01;
    pitch = Math.max(-1.4, Math.min(1.4, pitch + (e.clientY - dragging[1]) * 0.01));
    dragging = [e.clientX, e.clientY];
    show(state.frame);
  });
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault();
    distance = Math.max(0.5, Math.min(30, distance * (e.deltaY > 0 ? 1.1 : 0.9)));
    show(state.frame);
  }, { passive: false });
  show(0);
})();
