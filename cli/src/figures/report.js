// The report's player: the arm along the recorded trajectory, a play/pause button, a time
// scrubber and a cursor on every time chart. The page works from disk: no network, no modules.
// `#frame=K` or `#at=F` (0 ≤ F ≤ 1) in the address sets the starting frame; `play` in it starts
// playing.
(function () {
  "use strict";
  var SVG = "http://www.w3.org/2000/svg";
  var statusLine = document.getElementById("status");
  function report(state, text) {
    document.body.setAttribute("data-status", state);
    statusLine.textContent = text;
  }
  window.addEventListener("error", function (event) {
    report("error", "error: " + event.message);
  });

  // The x and y mappings of a chart frame (see Panel::frame in the Rust source).
  function mapping(frame) {
    var n = function (name) { return parseFloat(frame.getAttribute("data-" + name)); };
    return {
      x: function (v) { return n("left") + (v - n("x-lo")) / (n("x-hi") - n("x-lo")) * n("width"); },
      y: function (v) { return n("top") + (1 - (v - n("y-lo")) / (n("y-hi") - n("y-lo"))) * n("height"); },
      top: n("top"),
      bottom: n("top") + n("height")
    };
  }

  // A number of the readout: null where L has no value (a state outside the model's domain).
  function shown(x) {
    return x === null ? "undefined (outside the domain)" : x.toExponential(3);
  }

  function element(parent, name, attributes) {
    var node = document.createElementNS(SVG, name);
    Object.keys(attributes).forEach(function (key) { node.setAttribute(key, attributes[key]); });
    parent.appendChild(node);
    return node;
  }

  function start() {
    var data = JSON.parse(document.getElementById("trajectory").textContent);
    var frames = data.t.length;
    if (frames === 0) { report("ok", "no samples were recorded"); return; }
    var armSvg = document.querySelector("#arm-view svg");
    var arm = mapping(armSvg.querySelector("g.frame"));
    var live = element(armSvg, "g", { id: "live-arm", stroke: "#0b3d91", "stroke-linecap": "round" });
    var baseLink = element(live, "line", { "stroke-width": 7 });
    var links = element(live, "polyline", { fill: "none", "stroke-width": 3.5, stroke: "#3d7ee6" });
    var joint = element(live, "circle", { r: 5, fill: "white", "stroke-width": 2.5 });
    var tip = element(live, "circle", { r: 4, fill: "#0b3d91", stroke: "none" });
    var linkJoints = data.r[0].slice(1).map(function () {
      return element(live, "rect", { width: 7, height: 7, fill: "white", "stroke-width": 2 });
    });

    var cursors = Array.prototype.map.call(document.querySelectorAll("#charts g.frame"), function (frame) {
      var map = mapping(frame);
      var line = element(frame.ownerSVGElement, "line", {
        "class": "cursor", stroke: "#e67e00", "stroke-width": 2, y1: map.top, y2: map.bottom
      });
      return { map: map, line: line };
    });

    var scrubber = document.getElementById("scrubber");
    var readout = document.getElementById("readout");
    var play = document.getElementById("play");
    scrubber.max = frames - 1;

    // Frames during a contact with an obstacle are drawn in the contact colour.
    var CONTACT = "#e6007e";
    function inContact(t) {
      return data.contacts.some(function (c) { return t >= c[0] && t <= c[1]; });
    }

    function show(i) {
      var touching = inContact(data.t[i]);
      live.setAttribute("stroke", touching ? CONTACT : "#0b3d91");
      links.setAttribute("stroke", touching ? CONTACT : "#3d7ee6");
      var theta = data.theta[i], c = Math.cos(theta), s = Math.sin(theta);
      var reach = data.base, points = [];
      var at = function (rho) { return arm.x(rho * c).toFixed(2) + "," + arm.y(rho * s).toFixed(2); };
      points.push(at(reach));
      data.r[i].forEach(function (r, k) {
        reach += r;
        points.push(at(reach));
        if (k < linkJoints.length) {
          linkJoints[k].setAttribute("x", arm.x(reach * c) - 3.5);
          linkJoints[k].setAttribute("y", arm.y(reach * s) - 3.5);
        }
      });
      baseLink.setAttribute("x1", arm.x(0)); baseLink.setAttribute("y1", arm.y(0));
      baseLink.setAttribute("x2", arm.x(data.base * c)); baseLink.setAttribute("y2", arm.y(data.base * s));
      links.setAttribute("points", points.join(" "));
      joint.setAttribute("cx", arm.x(data.base * c)); joint.setAttribute("cy", arm.y(data.base * s));
      tip.setAttribute("cx", arm.x(reach * c)); tip.setAttribute("cy", arm.y(reach * s));
      cursors.forEach(function (cursor) {
        var x = cursor.map.x(data.t[i]);
        cursor.line.setAttribute("x1", x); cursor.line.setAttribute("x2", x);
      });
      scrubber.value = i;
      readout.textContent = "t = " + data.t[i].toFixed(1) + "   L = " + shown(data.L[i]) +
        "   L\u0307 = " + shown(data.Ldot[i]);
      document.body.setAttribute("data-frame", i);
    }

    // Timers rather than animation frames: 30 frames a second is plenty, and timers also run
    // under a headless browser's virtual time, which lets a test watch the animation play.
    var playing = false, position = 0, last = null;
    var perSecond = Math.max(1, frames / 12); // the whole run in about twelve seconds
    function tick() {
      if (!playing) { return; }
      var now = window.performance.now();
      if (last !== null) { position = Math.min(frames - 1, position + (now - last) / 1000 * perSecond); }
      last = now;
      show(Math.floor(position));
      if (position >= frames - 1) { toggle(); } else { window.setTimeout(tick, 1000 / 30); }
    }
    function toggle() {
      playing = !playing;
      play.textContent = playing ? "Pause" : "Play";
      if (playing) {
        if (position >= frames - 1) { position = 0; }
        last = null;
        tick();
      }
    }
    play.addEventListener("click", toggle);
    scrubber.addEventListener("input", function () {
      position = parseInt(scrubber.value, 10);
      show(position);
    });

    var hash = window.location.hash;
    var frame = /frame=(\d+)/.exec(hash), fraction = /at=([0-9.]+)/.exec(hash);
    if (frame) { position = Math.min(frames - 1, parseInt(frame[1], 10)); }
    else if (fraction) { position = Math.round(Math.min(1, parseFloat(fraction[1])) * (frames - 1)); }
    show(position);
    if (/play/.test(hash)) { toggle(); }
    var box = armSvg.getBoundingClientRect();
    document.body.setAttribute("data-arm-box", [box.left, box.top, box.width, box.height].map(Math.round).join(","));
    report("ok", "ready: " + frames + " frames");
  }

  try { start(); } catch (error) { report("error", "error: " + error.message); }
})();
