// stepwise stability explorer. The data (window.STEPWISE_EXPLORER) comes from the Rust analysis:
// R = P/Q as coefficients, polished region boundaries and filled rings, limits. For those schemes
// this script only evaluates P/Q at the reader's point and draws. For the α family (modified
// Euler) the data gives R's coefficients as functions of α, and at the reader's α the script
// traces |R| = 1 itself (marching squares on ln|R|, each crossing bisected onto the curve along
// its grid edge) and finds the axis limits by marching along the axis and bisecting.
// No network, no framework.
(function () {
  "use strict";
  if (window.StepwiseExplorer) {
    window.StepwiseExplorer.initAll();
    return;
  }
  var SELFTEST = /(^|[#&])selftest\b/.test(window.location.hash);
  var SCREENSHOT = /(^|[#&])screenshot\b/.test(window.location.hash);
  var errors = [];
  if (SELFTEST) {
    window.addEventListener("error", function (e) {
      errors.push(String(e.message));
    });
    var origError = console.error;
    console.error = function () {
      errors.push(Array.prototype.join.call(arguments, " "));
      origError.apply(console, arguments);
    };
  }

  // Okabe–Ito, as the figures (src/plot).
  var PALETTE = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"];
  var STEPS = 24; // trajectory length n = 0..STEPS

  // ---- complex arithmetic and R = P/Q ---------------------------------------------------------
  function cmul(a, b) {
    return [a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]];
  }
  function cdiv(a, b) {
    var d = b[0] * b[0] + b[1] * b[1];
    return [(a[0] * b[0] + a[1] * b[1]) / d, (a[1] * b[0] - a[0] * b[1]) / d];
  }
  // Horner in increasing-power coefficients.
  function poly(c, z) {
    var acc = [0, 0];
    for (var k = c.length - 1; k >= 0; k--) {
      acc = cmul(acc, z);
      acc[0] += c[k];
    }
    return acc;
  }
  function amplification(s, z) {
    return cdiv(poly(s.numerator, z), poly(s.denominator, z));
  }
  function cabs(a) {
    return Math.hypot(a[0], a[1]);
  }

  // ---- the α family: R at any α, its region and axis limits ------------------------------------
  function familyId(fam, alpha) {
    return alpha === fam["default"] ? fam.id : fam.id + ":" + fam.parameter + "=" + String(alpha);
  }
  // |c(x + iy)|² by Horner without allocations (the trace evaluates R some 10⁵ times).
  function abs2(c, x, y) {
    var re = 0, im = 0;
    for (var k = c.length - 1; k >= 0; k--) {
      var t = re * x - im * y + c[k];
      im = re * y + im * x;
      re = t;
    }
    return re * re + im * im;
  }
  // ln|R| + 1e-13, clamped: a node is stable when this is < 0 (as the Rust region code).
  function level(s, z) {
    var v = 0.5 * Math.log(abs2(s.numerator, z[0], z[1]) / abs2(s.denominator, z[0], z[1])) + 1e-13;
    return isNaN(v) ? 50 : Math.max(-50, Math.min(50, v));
  }
  // The crossing of ln|R| + 1e-13 = 0 on the segment from a (stable, value fa < 0) to b (not,
  // fb ≥ 0): the Illinois variant of regula falsi, bisection as a fallback, to the last bits of
  // the parameter (as the Rust region code's polish).
  function polish(s, a, b, fa, fb) {
    var t0 = 0, t1 = 1, f0 = fa, f1 = fb, side = 0;
    var at = function (t) { return [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]; };
    for (var k = 0; k < 100 && t1 - t0 > 1e-15; k++) {
      var t = Math.abs(f0) < 50 && Math.abs(f1) < 50 ? (t0 * f1 - t1 * f0) / (f1 - f0) : 0.5 * (t0 + t1);
      if (!(t > t0 && t < t1)) t = 0.5 * (t0 + t1);
      var ft = level(s, at(t));
      if (ft < 0) {
        t0 = t;
        f0 = ft;
        if (side === -1) f1 *= 0.5;
        side = -1;
      } else {
        if (ft === 0) return at(t);
        t1 = t;
        f1 = ft;
        if (side === 1) f0 *= 0.5;
        side = 1;
      }
    }
    return at(Math.abs(f0) <= Math.abs(f1) ? t0 : t1);
  }
  // Marching squares over the view: boundary segments (stable side on the left) and, per cell,
  // the stable part as a counter-clockwise polygon (filled together with the non-zero rule).
  function trace(s, view, n) {
    var w = view.re[1] - view.re[0], h = view.im[1] - view.im[0];
    var nx = w >= h ? n : Math.max(2, Math.round((n * w) / h));
    var ny = w >= h ? Math.max(2, Math.round((n * h) / w)) : n;
    var hx = w / nx, hy = h / ny;
    var node = function (i, j) {
      return [i === nx ? view.re[1] : view.re[0] + i * hx, j === ny ? view.im[1] : view.im[0] + j * hy];
    };
    var f = [];
    for (var j = 0; j <= ny; j++) {
      var row = [];
      for (var i = 0; i <= nx; i++) row.push(level(s, node(i, j)));
      f.push(row);
    }
    var cache = {};
    // Edge k of cell (i, j): 0 bottom, 1 right, 2 top, 3 left; one key per grid edge.
    var edgeKey = function (i, j, k) {
      if (k === 0) return "h" + (j * nx + i);
      if (k === 2) return "h" + ((j + 1) * nx + i);
      if (k === 1) return "v" + (j * (nx + 1) + i + 1);
      return "v" + (j * (nx + 1) + i);
    };
    var boundary = [], cells = [];
    for (j = 0; j < ny; j++) {
      for (i = 0; i < nx; i++) {
        var fc = [f[j][i], f[j][i + 1], f[j + 1][i + 1], f[j + 1][i]];
        var inside = (fc[0] < 0) + (fc[1] < 0) + (fc[2] < 0) + (fc[3] < 0);
        if (inside === 0) continue;
        var zc = [node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)];
        if (inside === 4) {
          cells.push(zc);
          continue;
        }
        var c = [fc[0] < 0, fc[1] < 0, fc[2] < 0, fc[3] < 0];
        var cross = function (k) {
          var key = edgeKey(i, j, k);
          if (!(key in cache)) {
            var a = k, b = (k + 1) % 4;
            cache[key] = c[a] ? polish(s, zc[a], zc[b], fc[a], fc[b]) : polish(s, zc[b], zc[a], fc[b], fc[a]);
          }
          return cache[key];
        };
        var starts = [], ends = [];
        for (var k = 0; k < 4; k++) {
          if (c[k] && !c[(k + 1) % 4]) starts.push(k);
          if (!c[k] && c[(k + 1) % 4]) ends.push(k);
        }
        var joined = true;
        if (starts.length === 1) {
          boundary.push([cross(starts[0]), cross(ends[0])]);
        } else {
          // A saddle: the centre decides whether the two stable corners connect.
          joined = level(s, [zc[0][0] + 0.5 * hx, zc[0][1] + 0.5 * hy]) < 0;
          starts.forEach(function (st) {
            boundary.push([cross(st), cross(joined ? (st + 1) % 4 : (st + 3) % 4)]);
          });
        }
        if (joined) {
          var poly = [];
          for (k = 0; k < 4; k++) {
            if (c[k]) poly.push(zc[k]);
            if (c[k] !== c[(k + 1) % 4]) poly.push(cross(k));
          }
          cells.push(poly);
        } else {
          for (k = 0; k < 4; k++) if (c[k]) cells.push([cross((k + 3) % 4), zc[k], cross(k)]);
        }
      }
    }
    return { boundary: boundary, cells: cells };
  }
  // The largest t with |R(d t')| ≤ 1 (to 1e-14) on [0, t] of a polynomial R: 0 when the margin
  // |Q(dt)|² − |P(dt)|² starts negative; else a march with steps of 0.1 % (from 10⁻³) and a
  // bisection of the first unstable step.
  function axisLimit(s, d) {
    var mod2 = function (c) {
      var out = [];
      for (var j = 0; j < c.length; j++) {
        for (var k = 0; k < c.length; k++) {
          var dj = [1, 0], dk = [1, 0];
          for (var m = 0; m < j; m++) dj = cmul(dj, d);
          for (m = 0; m < k; m++) dk = cmul(dk, [d[0], -d[1]]);
          var t = c[j] * c[k] * cmul(dj, dk)[0];
          out[j + k] = (out[j + k] || 0) + t;
        }
      }
      return out;
    };
    var q = mod2(s.denominator), p = mod2(s.numerator), margin = [];
    for (var k = 0; k < Math.max(p.length, q.length); k++) margin.push((q[k] || 0) - (p[k] || 0));
    for (k = 1; k < margin.length; k++) {
      if (Math.abs(margin[k]) > 1e-13) {
        if (margin[k] < 0) return 0;
        break;
      }
    }
    var bad = function (t) { return cabs(amplification(s, [d[0] * t, d[1] * t])) > 1 + 1e-14; };
    var lo = 0, t = 1e-3;
    while (!bad(t)) {
      if (t > 1e6) return null;
      lo = t;
      t = Math.max(t * 1.001, t + 1e-3);
    }
    var hi = t;
    for (k = 0; k < 200 && hi - lo > 1e-16 * hi; k++) {
      var mid = 0.5 * (lo + hi);
      if (bad(mid)) hi = mid;
      else lo = mid;
    }
    return lo;
  }
  function familyAt(data, alpha) {
    var fam = data.family;
    var s = {
      id: familyId(fam, alpha),
      name: fam.name,
      numerator: fam.numerator.map(function (c) { return c[0] + c[1] * alpha; }),
      denominator: fam.denominator.slice()
    };
    var t = trace(s, data.view, fam.resolution);
    s.boundary = t.boundary;
    s.rings = t.cells;
    s.real_stability_limit = axisLimit(s, [-1, 0]);
    s.imag_stability_limit = axisLimit(s, [0, 1]);
    return s;
  }

  // ---- formatting ------------------------------------------------------------------------------
  function fmt(v, digits) {
    if (!isFinite(v)) return v > 0 ? "∞" : v < 0 ? "−∞" : "NaN";
    var s = Math.abs(v) >= 1e6 || (Math.abs(v) < 1e-4 && v !== 0) ? v.toExponential(digits - 1) : v.toFixed(digits);
    return s.replace("-", "−");
  }
  function fmtComplex(z, digits) {
    var im = Math.abs(z[1]);
    return fmt(z[0], digits) + (z[1] < 0 ? " − " : " + ") + fmt(im, digits) + "i";
  }
  function fmtLimit(l) {
    return l === null ? "∞" : String(+l.toPrecision(7)).replace("-", "−");
  }
  function el(tag, attrs, text) {
    var e = document.createElement(tag);
    for (var k in attrs) if (Object.prototype.hasOwnProperty.call(attrs, k)) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    return e;
  }

  // ---- one widget ------------------------------------------------------------------------------
  function Explorer(root, data) {
    this.root = root;
    this.data = data;
    this.view = data.view;
    var fam = data.family;
    this.entries = data.schemes.map(function (s) {
      return { id: s.id, name: s.name, family: false, scheme: s };
    });
    // The family goes after the explicit second-order schemes (catalogue order).
    var famEntry = { id: fam.id, name: fam.name, family: true, scheme: null };
    var at = 0;
    for (var i = 0; i < this.entries.length; i++) if (this.entries[i].id === "heun") at = i + 1;
    this.entries.splice(at, 0, famEntry);
    this.alpha = fam["default"];
    this.familyCache = null;
    var wanted = (root.getAttribute("data-schemes") || "forward-euler").split(",");
    this.entries.forEach(function (e) {
      e.selected = wanted.indexOf(e.id) >= 0;
    });
    this.recolor();
    var z0 = (root.getAttribute("data-z") || "-1,0.5").split(",").map(Number);
    this.scene = null;
    var sceneId = root.getAttribute("data-scene");
    if (sceneId) {
      this.scene = data.scenes.filter(function (s) { return s.id === sceneId; })[0] || null;
    }
    if (this.scene) {
      var l = this.scene.eigenvalues[this.scene.limiting];
      this.lambda = [l[0], l[1]];
      this.dt = this.scene.frame_dt;
      this.dtRange = [this.scene.frame_dt / 100, this.scene.frame_dt * 4];
    } else {
      this.dt = 0.1;
      this.lambda = [z0[0] / this.dt, z0[1] / this.dt];
      this.dtRange = [1e-3, 10];
    }
    this.dragging = false;
    this.build();
    this.recolor();
    this.update();
  }

  // Colours follow the order of the selected schemes, as in the figures (series k, k = 0, 1, …).
  Explorer.prototype.recolor = function () {
    var k = 0;
    this.entries.forEach(function (e) {
      e.color = e.selected ? PALETTE[k++ % PALETTE.length] : null;
      if (e.swatch) {
        e.swatch.style.background = e.color || "transparent";
        e.swatch.style.visibility = e.color ? "visible" : "hidden";
      }
    });
  };

  Explorer.prototype.z = function () {
    return [this.lambda[0] * this.dt, this.lambda[1] * this.dt];
  };

  Explorer.prototype.build = function () {
    var self = this;
    var root = this.root;
    root.textContent = "";
    root.classList.add("sx-root");
    var controls = el("div", { class: "sx-controls" });
    var fs = el("fieldset", { class: "sx-schemes" });
    fs.appendChild(el("legend", {}, "Schemes"));
    this.entries.forEach(function (e) {
      var lab = el("label", { class: "sx-scheme" });
      var box = el("input", { type: "checkbox", "data-scheme": e.id });
      box.checked = e.selected;
      box.addEventListener("change", function () {
        e.selected = box.checked;
        self.recolor();
        self.update();
      });
      var sw = el("span", { class: "sx-swatch" });
      e.swatch = sw;
      lab.appendChild(box);
      lab.appendChild(sw);
      lab.appendChild(document.createTextNode(e.family ? e.name + " (α)" : e.name));
      fs.appendChild(lab);
    });
    controls.appendChild(fs);

    var params = el("div", { class: "sx-params" });
    // α slider: any α of the family's range (the page traces the region at each).
    var fam = this.data.family;
    var alphaLab = el("label", { class: "sx-row" });
    this.alphaRow = alphaLab;
    alphaLab.appendChild(el("span", { class: "sx-name" }, "α (modified Euler)"));
    this.alphaInput = el("input", { type: "range", min: String(fam.range[0]), max: String(fam.range[1]), step: "0.001", class: "sx-alpha", "aria-label": "α" });
    this.alphaInput.value = String(this.alpha);
    this.alphaOut = el("output", { class: "sx-value" });
    this.alphaInput.addEventListener("input", function () {
      var a = Number(self.alphaInput.value);
      if (isFinite(a) && a > 0) {
        self.alpha = a;
        self.update();
      }
    });
    alphaLab.appendChild(this.alphaInput);
    alphaLab.appendChild(this.alphaOut);
    params.appendChild(alphaLab);

    // Δt on a log scale.
    var dtLab = el("label", { class: "sx-row" });
    dtLab.appendChild(el("span", { class: "sx-name" }, "Δt"));
    this.dtInput = el("input", { type: "range", min: "0", max: "1000", step: "1", class: "sx-dt" });
    this.dtOut = el("output", { class: "sx-value" });
    this.dtInput.addEventListener("input", function () {
      var t = Number(self.dtInput.value) / 1000;
      var lo = Math.log(self.dtRange[0]), hi = Math.log(self.dtRange[1]);
      self.dt = Math.exp(lo + t * (hi - lo));
      self.update();
    });
    dtLab.appendChild(this.dtInput);
    dtLab.appendChild(this.dtOut);
    params.appendChild(dtLab);

    // λ typed in (fixed by the scene in the particle variant).
    var lamRow = el("div", { class: "sx-row" });
    lamRow.appendChild(el("span", { class: "sx-name" }, "λ"));
    this.lamRe = el("input", { type: "number", step: "any", class: "sx-num", "aria-label": "Re λ" });
    this.lamIm = el("input", { type: "number", step: "any", class: "sx-num", "aria-label": "Im λ" });
    var onLam = function () {
      if (self.scene) {
        self.update(); // λ is the scene's: show it again
        return;
      }
      var re = Number(self.lamRe.value), im = Number(self.lamIm.value);
      if (self.lamRe.value !== "" && self.lamIm.value !== "" && isFinite(re) && isFinite(im)) {
        self.lambda = [re, im];
        self.update(true);
      }
    };
    this.lamRe.addEventListener("change", onLam);
    this.lamIm.addEventListener("change", onLam);
    lamRow.appendChild(this.lamRe);
    lamRow.appendChild(document.createTextNode(" + "));
    lamRow.appendChild(this.lamIm);
    lamRow.appendChild(document.createTextNode(" i"));
    if (this.scene) {
      this.lamRe.disabled = true;
      this.lamIm.disabled = true;
      lamRow.appendChild(el("span", { class: "sx-note" }, " (scene " + this.scene.id + ")"));
    }
    params.appendChild(lamRow);
    this.zOut = el("p", { class: "sx-z", "aria-live": "polite" });
    params.appendChild(this.zOut);
    controls.appendChild(params);
    root.appendChild(controls);

    var plots = el("div", { class: "sx-plots" });
    var hint = this.scene
      ? "The stability plane. Drag the point along its ray, or use the arrow keys, to change Δt."
      : "The stability plane. Drag the point z = λΔt, or use the arrow keys (Shift: small steps).";
    this.plane = el("canvas", { class: "sx-plane", tabindex: "0", role: "application", "aria-roledescription": "stability plane", "aria-label": hint });
    this.traj = el("canvas", { class: "sx-traj", role: "img", "aria-label": "The trajectory x_n = R(z)^n x_0 of each scheme" });
    var left = el("figure", { class: "sx-fig" });
    left.appendChild(this.plane);
    left.appendChild(el("figcaption", {}, this.scene ? "z = λΔt of the scene's eigenvalues; shaded: |R(z)| ≤ 1" : "z = λΔt; shaded: |R(z)| ≤ 1"));
    var right = el("figure", { class: "sx-fig" });
    right.appendChild(this.traj);
    right.appendChild(el("figcaption", {}, "Re xₙ, xₙ = R(z)ⁿ x₀, x₀ = 1; grey: exact eⁿᶻ"));
    plots.appendChild(left);
    plots.appendChild(right);
    root.appendChild(plots);

    var tableBox = el("div", { class: "sx-tablebox" });
    this.table = el("table", { class: "sx-table" });
    var head = el("tr");
    ["scheme", "|R(z)|", "R(z)", "|x" + sub(STEPS) + "|", "real limit", "imag. limit"].forEach(function (h) {
      head.appendChild(el("th", { scope: "col" }, h));
    });
    var thead = el("thead");
    thead.appendChild(head);
    this.table.appendChild(thead);
    this.tbody = el("tbody");
    this.table.appendChild(this.tbody);
    tableBox.appendChild(this.table);
    root.appendChild(tableBox);

    // Pointer: press, drag, release (listeners on the window while dragging).
    var move = function (ev) {
      if (!self.dragging) return;
      self.setFromPointer(ev);
      ev.preventDefault();
    };
    var up = function () {
      self.dragging = false;
      window.removeEventListener("pointermove", move);
      window.removeEventListener("pointerup", up);
    };
    this.plane.addEventListener("pointerdown", function (ev) {
      self.dragging = true;
      self.plane.focus({ preventScroll: true });
      self.setFromPointer(ev);
      window.addEventListener("pointermove", move);
      window.addEventListener("pointerup", up);
      ev.preventDefault();
    });
    this.plane.addEventListener("keydown", function (ev) {
      if (self.onKey(ev)) {
        ev.preventDefault();
        ev.stopPropagation();
      }
    });
    this.plane.addEventListener("focus", function () { self.drawPlane(); });
    this.plane.addEventListener("blur", function () { self.drawPlane(); });
    // Arrow keys inside the widget (sliders, fields) must not turn the book's page.
    root.addEventListener("keydown", function (ev) {
      if (/^Arrow/.test(ev.key)) ev.stopPropagation();
    });
    if (window.ResizeObserver) {
      new ResizeObserver(function () { self.draw(); }).observe(plots);
    }
    window.addEventListener("resize", function () { self.draw(); });
  };

  function sub(n) {
    var d = "₀₁₂₃₄₅₆₇₈₉";
    return String(n).replace(/[0-9]/g, function (c) { return d[Number(c)]; });
  }

  // Keyboard: arrows move z by a step (Shift: a tenth); with a scene, they scale Δt.
  Explorer.prototype.keyStep = function (fine) {
    return ((this.view.re[1] - this.view.re[0]) / 80) * (fine ? 0.1 : 1);
  };
  Explorer.prototype.onKey = function (ev) {
    var dx = 0, dy = 0;
    if (ev.key === "ArrowLeft") dx = -1;
    else if (ev.key === "ArrowRight") dx = 1;
    else if (ev.key === "ArrowUp") dy = 1;
    else if (ev.key === "ArrowDown") dy = -1;
    else return false;
    if (this.scene) {
      var f = Math.pow(2, (ev.shiftKey ? 1 / 32 : 1 / 8) * (dx + dy));
      this.dt = clamp(this.dt * f, this.dtRange[0], this.dtRange[1]);
    } else {
      var h = this.keyStep(ev.shiftKey);
      var z = this.z();
      this.setZ([z[0] + dx * h, z[1] + dy * h]);
    }
    this.update();
    return true;
  };

  function clamp(v, lo, hi) {
    return Math.min(hi, Math.max(lo, v));
  }

  Explorer.prototype.setZ = function (z) {
    var v = this.view;
    z = [clamp(z[0], v.re[0], v.re[1]), clamp(z[1], v.im[0], v.im[1])];
    if (this.scene) {
      // λ is the scene's: only Δt moves, to the point of the ray nearest the pointer.
      var l = this.lambda;
      var t = (z[0] * l[0] + z[1] * l[1]) / (l[0] * l[0] + l[1] * l[1]);
      this.dt = clamp(t, this.dtRange[0], this.dtRange[1]);
    } else {
      this.lambda = [z[0] / this.dt, z[1] / this.dt];
    }
  };

  Explorer.prototype.setFromPointer = function (ev) {
    var r = this.plane.getBoundingClientRect();
    var c = this.plane;
    this.setZ(this.fromPixel(ev.clientX - r.left - c.clientLeft, ev.clientY - r.top - c.clientTop));
    this.update();
  };

  // Plane geometry in CSS pixels.
  Explorer.prototype.layout = function () {
    var w = this.plane.clientWidth || 400;
    var v = this.view;
    var h = (w * (v.im[1] - v.im[0])) / (v.re[1] - v.re[0]);
    return { w: w, h: h };
  };
  Explorer.prototype.toPixel = function (z) {
    var g = this.layout(), v = this.view;
    return [((z[0] - v.re[0]) / (v.re[1] - v.re[0])) * g.w, ((v.im[1] - z[1]) / (v.im[1] - v.im[0])) * g.h];
  };
  Explorer.prototype.fromPixel = function (x, y) {
    var g = this.layout(), v = this.view;
    return [v.re[0] + (x / g.w) * (v.re[1] - v.re[0]), v.im[1] - (y / g.h) * (v.im[1] - v.im[0])];
  };

  Explorer.prototype.schemeOf = function (e) {
    if (!e.family) return e.scheme;
    if (!this.familyCache || this.familyCache.alpha !== this.alpha) {
      this.familyCache = { alpha: this.alpha, scheme: familyAt(this.data, this.alpha) };
    }
    return this.familyCache.scheme;
  };
  Explorer.prototype.selected = function () {
    return this.entries.filter(function (e) { return e.selected; });
  };

  Explorer.prototype.update = function (fromLambda) {
    var self = this;
    var z = this.z();
    var fam = this.data.family;
    var alpha = this.alpha;
    this.alphaOut.textContent = alpha === fam["default"] && Math.abs(alpha - 2 / 3) < 1e-15 ? "2/3" : String(+alpha.toPrecision(4));
    var famShown = this.entries.some(function (e) { return e.family && e.selected; });
    this.alphaRow.style.display = famShown ? "" : "none";
    var lo = Math.log(this.dtRange[0]), hi = Math.log(this.dtRange[1]);
    this.dtInput.value = String(Math.round(((Math.log(this.dt) - lo) / (hi - lo)) * 1000));
    this.dtOut.textContent = this.scene
      ? fmt(this.dt, 5) + " s (frame/" + fmt(this.scene.frame_dt / this.dt, 2) + ")"
      : fmt(this.dt, 4);
    if (!fromLambda || this.scene) {
      this.lamRe.value = String(+this.lambda[0].toPrecision(10));
      this.lamIm.value = String(+this.lambda[1].toPrecision(10));
    }
    var v = this.view;
    var outside = z[0] < v.re[0] || z[0] > v.re[1] || z[1] < v.im[0] || z[1] > v.im[1];
    this.zOut.textContent = "z = λΔt = " + fmtComplex(z, 4) + (outside ? " (outside the plot)" : "");
    this.zOut.setAttribute("data-re", String(z[0]));
    this.zOut.setAttribute("data-im", String(z[1]));
    this.zOut.setAttribute("data-dt", String(this.dt));

    this.tbody.textContent = "";
    this.selected().forEach(function (e) {
      var s = self.schemeOf(e);
      var r = amplification(s, z);
      var a = cabs(r);
      var tr = el("tr", { "data-scheme": s.id });
      var name = el("td");
      var sw = el("span", { class: "sx-swatch" });
      sw.style.background = e.color;
      name.appendChild(sw);
      name.appendChild(document.createTextNode(e.family ? e.name + " α=" + self.alphaOut.textContent : e.name));
      tr.appendChild(name);
      // |R| first: on a narrow screen it stays in view.
      tr.appendChild(el("td", { class: "sx-abs " + (a <= 1 ? "sx-stable" : "sx-unstable") }, a.toPrecision(12)));
      tr.appendChild(el("td", {}, fmtComplex(r, 6)));
      tr.appendChild(el("td", {}, fmt(Math.pow(a, STEPS), 4)));
      tr.appendChild(el("td", {}, fmtLimit(s.real_stability_limit)));
      tr.appendChild(el("td", {}, fmtLimit(s.imag_stability_limit)));
      self.tbody.appendChild(tr);
    });
    this.draw();
  };

  Explorer.prototype.draw = function () {
    this.drawPlane();
    this.drawTrajectory();
  };

  function setupCanvas(c, w, h) {
    var dpr = window.devicePixelRatio || 1;
    c.style.height = h + "px";
    c.width = Math.round(w * dpr);
    c.height = Math.round(h * dpr);
    var ctx = c.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return ctx;
  }

  function path(ctx, self, pts) {
    for (var k = 0; k < pts.length; k++) {
      var p = self.toPixel(pts[k]);
      if (k === 0) ctx.moveTo(p[0], p[1]);
      else ctx.lineTo(p[0], p[1]);
    }
  }

  Explorer.prototype.drawPlane = function () {
    var self = this, v = this.view;
    var g = this.layout();
    var ctx = setupCanvas(this.plane, g.w, g.h);
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, g.w, g.h);
    // Grid at integers.
    ctx.lineWidth = 1;
    ctx.strokeStyle = "#e8e8e8";
    ctx.beginPath();
    for (var x = Math.ceil(v.re[0]); x <= v.re[1]; x++) path(ctx, this, [[x, v.im[0]], [x, v.im[1]]]);
    for (var y = Math.ceil(v.im[0]); y <= v.im[1]; y++) path(ctx, this, [[v.re[0], y], [v.re[1], y]]);
    ctx.stroke();
    var sel = this.selected();
    // Regions: fill (non-zero winding), then boundaries.
    sel.forEach(function (e) {
      var s = self.schemeOf(e);
      ctx.beginPath();
      s.rings.forEach(function (ring) { path(ctx, self, ring); ctx.closePath(); });
      ctx.globalAlpha = 0.13;
      ctx.fillStyle = e.color;
      ctx.fill("nonzero");
      ctx.globalAlpha = 1;
    });
    // Axes.
    ctx.strokeStyle = "#808080";
    ctx.lineWidth = 1.2;
    ctx.beginPath();
    path(ctx, this, [[v.re[0], 0], [v.re[1], 0]]);
    path(ctx, this, [[0, v.im[0]], [0, v.im[1]]]);
    ctx.stroke();
    sel.forEach(function (e) {
      var s = self.schemeOf(e);
      ctx.strokeStyle = e.color;
      ctx.lineWidth = 2;
      ctx.lineCap = "round";
      ctx.lineJoin = "round";
      ctx.beginPath();
      s.boundary.forEach(function (c) { path(ctx, self, c); });
      ctx.stroke();
      ctx.lineCap = "butt";
      // Limits on the axes: ticks at −real limit and ±imaginary limit.
      ctx.lineWidth = 3;
      ctx.beginPath();
      var t = 0.12;
      if (s.real_stability_limit !== null) path(ctx, self, [[-s.real_stability_limit, -t], [-s.real_stability_limit, t]]);
      if (s.imag_stability_limit !== null && s.imag_stability_limit > 0) {
        path(ctx, self, [[-t, s.imag_stability_limit], [t, s.imag_stability_limit]]);
        path(ctx, self, [[-t, -s.imag_stability_limit], [t, -s.imag_stability_limit]]);
      }
      ctx.stroke();
    });
    // Tick labels.
    ctx.fillStyle = "#555";
    ctx.font = "11px sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (x = Math.ceil(v.re[0]); x <= v.re[1]; x++) {
      if (x === 0 || x === v.re[0] || x === v.re[1]) continue;
      var p = this.toPixel([x, 0]);
      ctx.fillText(fmtTick(x), p[0], p[1] + 3);
    }
    ctx.textAlign = "left";
    ctx.textBaseline = "middle";
    for (y = Math.ceil(v.im[0]); y <= v.im[1]; y++) {
      if (y === 0 || y === v.im[0] || y === v.im[1]) continue;
      p = this.toPixel([0, y]);
      ctx.fillText(fmtTick(y) + "i", p[0] + 4, p[1]);
    }
    ctx.textAlign = "right";
    ctx.textBaseline = "bottom";
    ctx.fillText("Re z", g.w - 4, this.toPixel([0, 0])[1] - 3);
    ctx.textAlign = "left";
    ctx.textBaseline = "top";
    ctx.fillText("Im z", this.toPixel([0, 0])[0] + 4, 4);

    var z = this.z();
    if (this.scene) {
      // The ray of the limiting eigenvalue, and every eigenvalue's λΔt.
      var l = this.lambda;
      var far = 2 * (Math.abs(v.re[0]) + Math.abs(v.re[1]) + Math.abs(v.im[0]) + Math.abs(v.im[1])) / Math.hypot(l[0], l[1]);
      ctx.setLineDash([4, 4]);
      ctx.strokeStyle = "#999";
      ctx.lineWidth = 1;
      ctx.beginPath();
      path(ctx, this, [[0, 0], [l[0] * far, l[1] * far]]);
      ctx.stroke();
      ctx.setLineDash([]);
      this.scene.eigenvalues.forEach(function (ev, k) {
        if (k === self.scene.limiting) return;
        var q = self.toPixel([ev[0] * self.dt, ev[1] * self.dt]);
        ctx.strokeStyle = "#222";
        ctx.lineWidth = 1.5;
        ctx.beginPath();
        ctx.arc(q[0], q[1], 4, 0, 2 * Math.PI);
        ctx.stroke();
      });
    }
    var q = this.toPixel(z);
    if (document.activeElement === this.plane) {
      ctx.strokeStyle = "#1a73e8";
      ctx.lineWidth = 3;
      ctx.beginPath();
      ctx.arc(q[0], q[1], 11, 0, 2 * Math.PI);
      ctx.stroke();
    }
    ctx.fillStyle = "#111";
    ctx.strokeStyle = "#fff";
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.arc(q[0], q[1], 6, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
    ctx.fillStyle = "#111";
    ctx.font = "12px sans-serif";
    ctx.textAlign = q[0] > g.w * 0.7 ? "right" : "left";
    ctx.textBaseline = "bottom";
    ctx.fillText(this.scene ? "λΔt" : "z", q[0] + (q[0] > g.w * 0.7 ? -9 : 9), q[1] - 6);
  };

  function fmtTick(v) {
    return String(v).replace("-", "−");
  }

  Explorer.prototype.drawTrajectory = function () {
    var self = this;
    var w = this.traj.clientWidth || 400;
    var h = Math.max(200, Math.min(320, w * 0.75));
    var ctx = setupCanvas(this.traj, w, h);
    var m = { l: 36, r: 10, t: 10, b: 24 };
    var ymax = 1.6;
    var X = function (n) { return m.l + (n / STEPS) * (w - m.l - m.r); };
    var Y = function (y) { return m.t + ((ymax - y) / (2 * ymax)) * (h - m.t - m.b); };
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, w, h);
    ctx.strokeStyle = "#e8e8e8";
    ctx.lineWidth = 1;
    ctx.beginPath();
    [-1.5, -1, -0.5, 0.5, 1, 1.5].forEach(function (y) { ctx.moveTo(m.l, Y(y)); ctx.lineTo(w - m.r, Y(y)); });
    ctx.stroke();
    ctx.strokeStyle = "#808080";
    ctx.beginPath();
    ctx.moveTo(m.l, Y(0));
    ctx.lineTo(w - m.r, Y(0));
    ctx.moveTo(m.l, m.t);
    ctx.lineTo(m.l, h - m.b);
    ctx.stroke();
    ctx.fillStyle = "#555";
    ctx.font = "11px sans-serif";
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    [-1, 0, 1].forEach(function (y) { ctx.fillText(fmtTick(y), m.l - 4, Y(y)); });
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (var n = 0; n <= STEPS; n += 4) ctx.fillText(String(n), X(n), h - m.b + 4);
    ctx.textAlign = "right";
    ctx.textBaseline = "bottom";
    ctx.fillText("n", w - m.r, h - m.b - 2);
    ctx.save();
    ctx.beginPath();
    ctx.rect(m.l, m.t, w - m.l - m.r, h - m.t - m.b);
    ctx.clip();
    var z = this.z();
    // The exact solution at t = nΔt: e^{nz}.
    ctx.strokeStyle = "#9a9a9a";
    ctx.setLineDash([5, 4]);
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    for (var k = 0; k <= 8 * STEPS; k++) {
      var t = k / 8;
      var y = Math.exp(t * z[0]) * Math.cos(t * z[1]);
      if (k === 0) ctx.moveTo(X(t), Y(clamp(y, -10, 10)));
      else ctx.lineTo(X(t), Y(clamp(y, -10, 10)));
    }
    ctx.stroke();
    ctx.setLineDash([]);
    this.selected().forEach(function (e) {
      var r = amplification(self.schemeOf(e), z);
      var x = [1, 0];
      var pts = [];
      for (var n = 0; n <= STEPS; n++) {
        pts.push(x[0]);
        x = cmul(x, r);
      }
      ctx.strokeStyle = e.color;
      ctx.fillStyle = e.color;
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      pts.forEach(function (y, n) {
        var yy = Y(clamp(y, -10, 10));
        if (n === 0) ctx.moveTo(X(n), yy);
        else ctx.lineTo(X(n), yy);
      });
      ctx.stroke();
      pts.forEach(function (y, n) {
        ctx.beginPath();
        ctx.arc(X(n), Y(clamp(y, -10, 10)), 2.6, 0, 2 * Math.PI);
        ctx.fill();
      });
    });
    ctx.restore();
  };

  // ---- self-test: synthetic pointer and keyboard input, results written into the page --------
  function state(ex, label, extra) {
    var rows = [];
    Array.prototype.forEach.call(ex.tbody.querySelectorAll("tr"), function (tr) {
      rows.push({ id: tr.getAttribute("data-scheme"), abs: tr.querySelector(".sx-abs").textContent });
    });
    var s = {
      label: label,
      re: ex.zOut.getAttribute("data-re"),
      im: ex.zOut.getAttribute("data-im"),
      dt: ex.zOut.getAttribute("data-dt"),
      rows: rows
    };
    for (var k in extra) if (Object.prototype.hasOwnProperty.call(extra, k)) s[k] = extra[k];
    return s;
  }
  function pointer(type, target, x, y) {
    var init = { bubbles: true, cancelable: true, clientX: x, clientY: y, pointerId: 1, isPrimary: true, pointerType: "mouse", button: 0, buttons: type === "pointerup" ? 0 : 1 };
    target.dispatchEvent(new PointerEvent(type, init));
  }
  function key(target, k, shift) {
    target.dispatchEvent(new KeyboardEvent("keydown", { key: k, bubbles: true, cancelable: true, shiftKey: !!shift }));
  }
  function selftest(ex) {
    var steps = [];
    steps.push(state(ex, "initial"));
    var from = ex.scene ? ex.z() : [-0.5, 0.5];
    var target = ex.scene ? [ex.z()[0] * 0.5, ex.z()[1] * 0.5] : [ex.z()[0] - 1.2, ex.z()[1] - 1.0];
    var p0 = ex.toPixel(from), p1 = ex.toPixel(target);
    var at = function (type, p) {
      var r = ex.plane.getBoundingClientRect();
      pointer(type, ex.plane, r.left + ex.plane.clientLeft + p[0], r.top + ex.plane.clientTop + p[1]);
    };
    at("pointerdown", p0);
    at("pointermove", [(p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2]);
    at("pointermove", p1);
    at("pointerup", p1);
    steps.push(state(ex, "pointer", { target: target, pixel: (ex.view.re[1] - ex.view.re[0]) / ex.layout().w }));
    // Keys that reach the document (where mdBook turns the page on Left/Right).
    var reached = [];
    var spy = function (ev) { reached.push(ev.key); };
    document.addEventListener("keydown", spy);
    ex.plane.focus({ preventScroll: true });
    key(ex.plane, "ArrowLeft");
    key(ex.plane, "ArrowLeft");
    key(ex.plane, "ArrowUp");
    key(ex.plane, "ArrowDown", true);
    var zKeys = ex.z();
    key(ex.dtInput, "ArrowRight");
    key(ex.plane, "x");
    document.removeEventListener("keydown", spy);
    var moved = ex.z()[0] !== zKeys[0] || ex.z()[1] !== zKeys[1];
    steps.push(state(ex, "keyboard", { step: ex.keyStep(false), keys: "Left Left Up Shift+Down", focused: document.activeElement === ex.plane, reached_document: reached, other_keys_moved: moved }));
    var fam = ex.data.family;
    ex.alphaInput.value = String(fam.range[1]);
    ex.alphaInput.dispatchEvent(new Event("input", { bubbles: true }));
    steps.push(state(ex, "alpha", { alpha: ex.alpha }));
    // An α between any grid: the page's own region and limits, for the test to check.
    ex.alphaInput.value = "0.3";
    ex.alphaInput.dispatchEvent(new Event("input", { bubbles: true }));
    var traced = ex.schemeOf(ex.entries.filter(function (e) { return e.family; })[0]);
    var points = [];
    traced.boundary.forEach(function (seg) { points.push(seg[0], seg[1]); });
    steps.push(state(ex, "alpha-continuous", {
      alpha: ex.alpha,
      family: { id: traced.id, real: traced.real_stability_limit, imag: traced.imag_stability_limit, boundary: points, cells: traced.rings.length }
    }));
    ex.dtInput.value = "420";
    ex.dtInput.dispatchEvent(new Event("input", { bubbles: true }));
    steps.push(state(ex, "dt"));
    ex.lamRe.value = "-20";
    ex.lamIm.value = "10";
    ex.lamRe.dispatchEvent(new Event("change", { bubbles: true }));
    steps.push(state(ex, "lambda", { lambda: [-20, 10] }));
    var out = el("pre", { id: "stepwise-selftest", "data-status": "done", hidden: "" });
    // The style sheet is loaded when the panel has its border (set only by explorer.css).
    var styled = window.getComputedStyle(ex.root).borderTopStyle === "solid";
    out.textContent = JSON.stringify({ steps: steps, errors: errors, styled: styled, widgets: document.querySelectorAll(".sx-root").length, scene: ex.scene ? ex.scene.id : null });
    document.body.appendChild(out);
  }

  // For a screenshot, bring the widget up under the page's first heading by hiding what lies
  // between them (headless Chromium's screenshots of a scrolled page come out blank).
  function frame(ex) {
    var node = ex.root;
    while (node.parentElement && node.parentElement !== document.body && node.parentElement.tagName !== "MAIN") {
      node = node.parentElement;
    }
    var main = node.parentElement;
    var h1 = main.querySelector("h1");
    for (var c = main.firstElementChild; c && c !== node; c = c.nextElementSibling) {
      if (c !== h1 && !c.contains(h1) && c.tagName !== "LINK" && c.tagName !== "SCRIPT") c.style.display = "none";
    }
    ex.draw();
  }

  var instances = [];
  function initAll() {
    var data = window.STEPWISE_EXPLORER;
    if (!data) {
      console.error("stepwise explorer: no data (explorer/data.js not loaded)");
      return;
    }
    Array.prototype.forEach.call(document.querySelectorAll(".stepwise-explorer:not(.sx-root)"), function (root) {
      instances.push(new Explorer(root, data));
    });
  }
  window.StepwiseExplorer = { initAll: initAll, instances: instances };
  initAll();
  if (SELFTEST) {
    var run = function () {
      if (instances.length === 0) {
        var out = el("pre", { id: "stepwise-selftest", "data-status": "no-widget" });
        out.textContent = JSON.stringify({ steps: [], errors: errors.concat(["no explorer widget on the page"]) });
        document.body.appendChild(out);
        return;
      }
      if (SCREENSHOT) frame(instances[0]);
      selftest(instances[0]);
    };
    if (document.readyState === "complete") setTimeout(run, 0);
    else window.addEventListener("load", function () { setTimeout(run, 0); });
  }
})();
