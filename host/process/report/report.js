/* report.js - draws the `ogm report` page from its data files
 *
 * Loaded before the data scripts (data/*.js), which call ogmData(KEY, VALUE)
 * (host/process/report_data.h); drawing starts on the window's load event.
 * The relighting data of a direction (data/relight/dNNNN.js) is loaded on
 * demand with a <script> element: browsers refuse fetch() from file://.
 * Every text from the data goes into the page as textContent, never as
 * markup. Chart.js (lib/chart.min.js, from Debian's libjs-chart.js) draws
 * the line plots; images and hemisphere maps are drawn on canvases here.
 *
 * For tests: window.OGM.ready is true once everything is drawn,
 * OGM.errors lists what went wrong (also on the console), OGM.csp the
 * Content-Security-Policy violations seen.
 */
'use strict';

var OGM = {data: Object.create(null), waits: Object.create(null),
           errors: [], csp: [], ready: false};

function ogmData(key, value) {
  OGM.data[key] = value;
  var w = OGM.waits[key];
  delete OGM.waits[key];
  (w || []).forEach(function (f) { f(value); });
}

document.addEventListener('securitypolicyviolation', function (e) {
  OGM.csp.push(e.violatedDirective + ' ' + e.blockedURI);
});

(function () {
  var UNIT = 'reflectance factor';

  function fail(what) {
    OGM.errors.push(String(what));
    console.error('report: ' + what);
    var s = document.getElementById('report-status');
    if (s) s.textContent = 'Problem: ' + OGM.errors.join('; ');
  }

  function el(tag, cls, text, parent) {
    var e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text !== undefined && text !== null) e.textContent = text;
    if (parent) parent.appendChild(e);
    return e;
  }

  /* {dtype, n, b64} -> Float32Array (cached on the value) */
  function floats(v) {
    if (v && v.arr) return v.arr;
    if (!v || !v.b64) return null;
    var bin = atob(v.b64), u8 = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) u8[i] = bin.charCodeAt(i);
    var dv = new DataView(u8.buffer), out = new Float32Array(v.n);
    if (v.dtype === 'f32') {
      for (i = 0; i < v.n; i++) out[i] = dv.getFloat32(4 * i, true);
    } else {
      for (i = 0; i < v.n; i++) out[i] = half(dv.getUint16(2 * i, true));
    }
    v.arr = out;
    delete v.b64;
    return out;
  }

  function half(h) {
    var s = h & 0x8000 ? -1 : 1, e = (h >> 10) & 31, m = h & 1023;
    if (e === 0) return s * m * Math.pow(2, -24);
    if (e === 31) return m ? NaN : s * Infinity;
    return s * (1 + m / 1024) * Math.pow(2, e - 15);
  }

  /* Loads a data script once; resolves with its value. */
  function load(key, src) {
    return new Promise(function (resolve, reject) {
      if (key in OGM.data) return resolve(OGM.data[key]);
      (OGM.waits[key] = OGM.waits[key] || []).push(resolve);
      var s = document.createElement('script');
      s.src = src;
      s.onerror = function () { reject(new Error('cannot load ' + src)); };
      document.body.appendChild(s);
    });
  }

  /* ---- colour ---- */
  var VIRIDIS = [[68, 1, 84], [72, 40, 120], [62, 73, 137], [49, 104, 142],
                 [38, 130, 142], [31, 158, 137], [53, 183, 121],
                 [110, 206, 88], [253, 231, 37]];

  function srgb(t) {
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    return 255 * (t <= 0.0031308 ? 12.92 * t
                                 : 1.055 * Math.pow(t, 1 / 2.4) - 0.055);
  }

  function ramp(stops, t) {
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    var x = t * (stops.length - 1), i = Math.min(Math.floor(x),
                                                 stops.length - 2);
    var f = x - i, a = stops[i], b = stops[i + 1];
    return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]),
            a[2] + f * (b[2] - a[2])];
  }

  var DIVERGING = [[33, 102, 172], [146, 197, 222], [247, 247, 247],
                   [244, 165, 130], [178, 24, 43]];

  /* value(s) -> [r,g,b]: map kinds 'rgb', 'grey', 'false', 'diverging' */
  function colour(kind, v, scale) {
    if (kind === 'diverging') return ramp(DIVERGING, 0.5 + v / (2 * scale));
    if (kind === 'false') return ramp(VIRIDIS, v / scale);
    var g = srgb(v / scale);
    return [g, g, g];
  }

  /* The q-quantile of some planes' values (a subsample for big ones). */
  function quantile(planes, q, abs) {
    var vals = [], step = 1, n = 0;
    planes.forEach(function (p) { n += p.length; });
    step = Math.max(1, Math.floor(n / 200000));
    planes.forEach(function (p) {
      for (var i = 0; i < p.length; i += step) {
        var v = abs ? Math.abs(p[i]) : p[i];
        if (isFinite(v)) vals.push(v);
      }
    });
    if (!vals.length) return 1;
    vals.sort(function (a, b) { return a - b; });
    var v = vals[Math.min(vals.length - 1, Math.floor(q * vals.length))];
    return v > 0 ? v : (vals[vals.length - 1] > 0 ? vals[vals.length - 1] : 1);
  }

  /* 3 significant digits, a real minus sign (U+2212) */
  function fmt(v) {
    if (!isFinite(v)) return '–';
    var a = Math.abs(v);
    var t = a !== 0 && (a < 1e-3 || a >= 1e4) ? a.toExponential(2)
                                              : a.toPrecision(3);
    return (v < 0 ? '\u2212' : '') + t;
  }

  /* A colour bar: a canvas with the ramp, 0/mid/max ticks and the unit. */
  function colourBar(parent, kind, scale, unit) {
    var c = el('canvas', 'cbar', null, parent), w = 300, h = 40;
    c.width = w;
    c.height = h;
    var g = c.getContext('2d');
    for (var x = 0; x < w; x++) {
      var t = x / (w - 1);
      var v = kind === 'diverging' ? (2 * t - 1) * scale : t * scale;
      var rgb = colour(kind, v, scale);
      g.fillStyle = 'rgb(' + rgb.map(Math.round).join(',') + ')';
      g.fillRect(x, 0, 1, 12);
    }
    g.fillStyle = '#222';
    g.font = '11px sans-serif';
    var lo = kind === 'diverging' ? -scale : 0;
    g.textAlign = 'left';
    g.fillText(fmt(lo), 0, 24);
    g.textAlign = 'center';
    g.fillText(fmt((lo + scale) / 2), w / 2, 24);
    g.textAlign = 'right';
    /* ≥: higher values are shown in the top colour */
    g.fillText((kind === 'diverging' ? '' : '≥ ') + fmt(scale), w, 24);
    g.textAlign = 'center';
    g.fillText(unit, w / 2, 37);
    return c;
  }

  /* ---- image panels with shared zoom/pan ---- */
  function View() { this.zoom = 1; this.cx = 0.5; this.cy = 0.5;
                    this.panels = []; }
  View.prototype.redraw = function () {
    this.panels.forEach(function (p) { p.draw(); });
  };
  View.prototype.zoomBy = function (f, cx, cy) {
    this.zoom = Math.min(64, Math.max(1, this.zoom * f));
    if (cx !== undefined) { this.cx = cx; this.cy = cy; }
    this.clamp();
    this.redraw();
  };
  View.prototype.clamp = function () {
    var h = 0.5 / this.zoom;
    this.cx = Math.min(1 - h, Math.max(h, this.cx));
    this.cy = Math.min(1 - h, Math.max(h, this.cy));
  };
  View.prototype.reset = function () {
    this.zoom = 1; this.cx = this.cy = 0.5; this.redraw();
  };

  /* planes: 1 (grey) or 3 (RGB) Float32Arrays of w*h; kind as colour() */
  function Panel(parent, title, view, w, h) {
    this.fig = el('figure', 'panel', null, parent);
    this.canvas = el('canvas', 'img', null, this.fig);
    var s = Math.max(1, Math.round(320 / Math.max(w, h)));
    this.canvas.width = Math.max(w * s, 320 * w / Math.max(w, h));
    this.canvas.height = Math.round(this.canvas.width * h / w);
    this.title = title;
    this.cap = el('figcaption', null, title, this.fig);
    this.readout = el('div', 'readout', '\u00a0', this.fig);
    this.bar = el('div', 'barbox', null, this.fig);
    this.view = view;
    this.w = w;
    this.h = h;
    this.off = document.createElement('canvas');
    this.off.width = w;
    this.off.height = h;
    view.panels.push(this);
    this.mouse();
  }
  Panel.prototype.set = function (planes, kind, scale, unit) {
    this.planes = planes;
    this.kind = kind;
    this.scale = scale;
    var n = this.w * this.h, g = this.off.getContext('2d');
    var img = g.createImageData(this.w, this.h), d = img.data;
    for (var i = 0; i < n; i++) {
      var rgb;
      if (planes.length === 3 && kind === 'rgb')
        rgb = [srgb(planes[0][i] / scale), srgb(planes[1][i] / scale),
               srgb(planes[2][i] / scale)];
      else
        rgb = colour(kind, planes[0][i], scale);
      d[4 * i] = rgb[0]; d[4 * i + 1] = rgb[1]; d[4 * i + 2] = rgb[2];
      d[4 * i + 3] = 255;
    }
    g.putImageData(img, 0, 0);
    var big = 0, lo = Infinity, hi = -Infinity;
    planes.forEach(function (p) {
      for (var j = 0; j < p.length; j++) {
        if (Math.abs(p[j]) > big) big = Math.abs(p[j]);
        if (p[j] < lo) lo = p[j];
        if (p[j] > hi) hi = p[j];
      }
    });
    /* a uniform image says so: one colour is then not a drawing fault */
    this.cap.textContent = this.title + (big < scale / 100
      ? ' — flat at this scale: largest |value| ' + fmt(big)
      : planes.length === 1 && lo === hi ? ' — uniform: every pixel ' +
        fmt(lo) : '');
    this.bar.textContent = '';
    colourBar(this.bar, kind === 'rgb' ? 'grey' : kind, scale,
              (unit || UNIT) + (kind === 'rgb' ? ' (per channel)' : ''));
    this.draw();
  };
  /* image pixel -> canvas transform of the shared view */
  Panel.prototype.tf = function () {
    var v = this.view, k = this.canvas.width / this.w * v.zoom;
    return {k: k, x: this.canvas.width / 2 - v.cx * this.w * k,
            y: this.canvas.height / 2 - v.cy * this.h * k};
  };
  Panel.prototype.draw = function () {
    var g = this.canvas.getContext('2d'), t = this.tf();
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.fillStyle = '#888';
    g.fillRect(0, 0, this.canvas.width, this.canvas.height);
    g.imageSmoothingEnabled = false;
    g.setTransform(t.k, 0, 0, t.k, t.x, t.y);
    g.drawImage(this.off, 0, 0);
    var r = this.view.region;
    if (r) {
      g.setTransform(1, 0, 0, 1, 0, 0);
      g.strokeStyle = '#ff00ff';
      g.lineWidth = 2;
      g.strokeRect(t.x + r.x0 * t.k, t.y + r.y0 * t.k, (r.x1 - r.x0) * t.k,
                   (r.y1 - r.y0) * t.k);
    }
  };
  /* canvas event -> image pixel coordinates (float) */
  Panel.prototype.pixel = function (e) {
    var b = this.canvas.getBoundingClientRect(), t = this.tf();
    var cx = (e.clientX - b.left) * this.canvas.width / b.width;
    var cy = (e.clientY - b.top) * this.canvas.height / b.height;
    return {x: (cx - t.x) / t.k, y: (cy - t.y) / t.k};
  };
  Panel.prototype.mouse = function () {
    var self = this, c = this.canvas, drag = null;
    c.addEventListener('wheel', function (e) {
      e.preventDefault();
      var p = self.pixel(e);
      self.view.zoomBy(e.deltaY < 0 ? 1.25 : 0.8, p.x / self.w, p.y / self.h);
    });
    c.addEventListener('mousedown', function (e) {
      drag = {p: self.pixel(e), cx: self.view.cx, cy: self.view.cy,
              sx: e.clientX, sy: e.clientY};
      e.preventDefault();
    });
    window.addEventListener('mouseup', function (e) {
      if (drag && self.view.mode === 'region' && self.view.onRegion) {
        var q = self.pixel(e);
        self.view.onRegion(drag.p, q);
      }
      drag = null;
    });
    c.addEventListener('mousemove', function (e) {
      var p = self.pixel(e), x = Math.floor(p.x), y = Math.floor(p.y);
      if (self.planes && x >= 0 && y >= 0 && x < self.w && y < self.h) {
        var i = y * self.w + x;
        var names = self.planes.length === 3 ? ['R ', 'G ', 'B '] : [''];
        self.readout.textContent = 'x ' + x + ', y ' + y + ': ' +
          self.planes.map(function (pl, k) {
            return names[k] + fmt(pl[i]);
          }).join(', ');
      }
      if (!drag || self.view.mode === 'region') return;
      var b = c.getBoundingClientRect(), v = self.view;
      v.cx = drag.cx - (e.clientX - drag.sx) / b.width / v.zoom;
      v.cy = drag.cy - (e.clientY - drag.sy) / b.height / v.zoom;
      v.clamp();
      v.redraw();
    });
  };

  function button(parent, text, f) {
    var b = el('button', null, text, parent);
    b.type = 'button';
    b.addEventListener('click', f);
    return b;
  }

  function select(parent, label, options, f) {
    var l = el('label', null, label + ' ', parent), s = el('select', null,
                                                            null, l);
    options.forEach(function (o) {
      var op = el('option', null, o[1], s);
      op.value = o[0];
    });
    s.addEventListener('change', function () { f(s.value); });
    return s;
  }

  function checkbox(parent, label, on, f) {
    var l = el('label', 'check', null, parent), c = el('input', null, null, l);
    c.type = 'checkbox';
    c.checked = on;
    el('span', null, ' ' + label, l);
    c.addEventListener('change', function () { f(c.checked); });
    return c;
  }

  function zoomControls(parent, view) {
    var z = el('span', 'zoom', null, parent);
    button(z, '−', function () { view.zoomBy(0.5); }).id = parent.id + '-out';
    button(z, '+', function () { view.zoomBy(2); }).id = parent.id + '-in';
    button(z, 'reset view', function () { view.reset(); }).id =
      parent.id + '-reset';
  }

  /* the planes of a component in a planar array of nc channels */
  function planes(arr, n, nc, first) {
    var out = [];
    for (var k = 0; k < nc; k++)
      out.push(arr.subarray((first + k) * n, (first + k + 1) * n));
    return out;
  }

  var COMPONENTS = [
    ['body_diffuse', 'body-colour diffuse', 3],
    ['light_diffuse', 'light-colour diffuse', 1],
    ['body_specular', 'body-colour specular', 3],
    ['light_specular', 'light-colour specular', 1]];

  /* ---- section: component images ---- */
  function imagesSection(meta, state) {
    var W = meta.image.w, H = meta.image.h, view = new View(), list = [];
    var ctl = document.getElementById('img-controls');
    var box = document.getElementById('img-panels');
    if (meta.image.input)
      list.push(['input', 'measured reflectance',
                 floats(OGM.data['full/input'])]);
    COMPONENTS.forEach(function (c) {
      list.push([c[0], c[1], floats(OGM.data['full/' + c[0]])]);
    });
    list.forEach(function (it) {
      it.push(new Panel(box, it[1], view, W, H));
      it.push(planes(it[2], W * H, it[2].length / (W * H), 0));
    });
    var opt = {scale: 'shared', grey: 'grey'};
    function paint() {
      var shared = quantile([].concat.apply([], list.map(function (it) {
        return it[4];
      })), 0.995);
      list.forEach(function (it) {
        var s = opt.scale === 'shared' ? shared : quantile(it[4], 0.995);
        it[3].set(it[4], it[4].length === 3 ? 'rgb' : opt.grey, s);
      });
      state.imageScale = shared;
    }
    select(ctl, 'scale', [['shared', 'one scale for all'],
                          ['image', 'per image']],
           function (v) { opt.scale = v; paint(); }).id = 'img-scale';
    select(ctl, 'grey components', [['grey', 'grey'],
                                    ['false', 'false colour']],
           function (v) { opt.grey = v; paint(); }).id = 'img-colour';
    zoomControls(ctl, view);
    select(ctl, 'drag', [['pan', 'pans'], ['region', 'selects region']],
           function (v) { view.mode = v; }).id = 'img-mode';
    view.mode = 'pan';
    paint();
    state.imageView = view;
    return view;
  }

  /* ---- section: against the simulator's truth ---- */
  function mean(p) {
    var s = 0;
    for (var i = 0; i < p.length; i++) s += p[i];
    return s / p.length;
  }

  function truthScores(scores) {
    var box = document.getElementById('truth-scores');
    var t = el('table', 'scores', null, box), hr = el('tr', null, null, t);
    t.id = 'truth-scores-table';
    ['component', 'channel', 'mean ours', 'mean truth', 'bias', 'RMSE',
     'rRMSE'].forEach(function (h) { el('th', null, h, hr); });
    var STATS = [['mean', 4], ['mean_truth', 4], ['bias', 4], ['rmse', 4],
                 ['relative_rmse', 'pct']];
    COMPONENTS.forEach(function (c) {
      var e = scores[c[0]] || {};
      ['all', 'R', 'G', 'B'].forEach(function (ch) {
        var s = e[ch];
        if (!s) return;
        var r = el('tr', ch === 'all' ? 'pooled' : null, null, t);
        el('th', null, ch === 'all' ? c[1] : '', r);
        el('td', null, ch === 'all' ? (c[2] === 3 ? 'R, G, B' : 'Y') : ch, r);
        STATS.forEach(function (st) {
          var v = s[st[0]], td;
          if (v === null || v === undefined || !isFinite(v))
            td = el('td', null, '–', r);
          else if (st[1] === 'pct')
            td = el('td', null, (100 * v).toFixed(1) + ' %', r);
          else
            td = el('td', null, (st[0] !== 'bias' ? '' : v < -5e-5 ? '\u2212'
                                 : v >= 5e-5 ? '+' : '') +
                    Math.abs(v).toFixed(st[1]), r);
          td.dataset.comp = c[0];
          td.dataset.ch = ch;
          td.dataset.stat = st[0];
          td.dataset.value = String(v);
        });
      });
    });
    el('p', 'note', 'Means, bias and RMSE in reflectance factor (white ' +
       'standard = 1); rRMSE in per cent.', box);
  }

  function truthSection(meta, state) {
    var tr = meta.truth, rows = document.getElementById('truth-rows');
    if (!tr || !rows) return;
    var W = meta.image.w, H = meta.image.h, n = W * H, view = new View();
    var ctl = document.getElementById('truth-controls');
    var d = meta.directions[meta.panel];
    var opt = {scale: 'component', ch: 'mean'}, list = [];
    COMPONENTS.forEach(function (c) {
      var nc = c[2], row = el('div', 'panels truthrow', null, rows);
      var ours = floats(OGM.data['full/' + c[0]]);
      var truth = floats(OGM.data['full/truth_' + c[0]]);
      var at = /specular/.test(c[0]) ? ' at θ = ' + d[0] + '°, φ = ' + d[1] +
               '°' : '';
      var it = {c: c, nc: nc, o: planes(ours, n, nc, 0),
                t: planes(truth, n, nc, 0),
                po: new Panel(row, c[1] + ', ours' + at, view, W, H),
                pt: new Panel(row, c[1] + ', truth' + at, view, W, H),
                pe: new Panel(row, c[1] + ', ours − truth', view, W, H)};
      it.po.canvas.id = 'truth-o-' + c[0];
      it.pt.canvas.id = 'truth-t-' + c[0];
      it.pe.canvas.id = 'truth-e-' + c[0];
      /* for tests: the channel means of what each panel draws */
      it.pt.canvas.dataset.means = it.t.map(mean).join(',');
      it.po.canvas.dataset.means = it.o.map(mean).join(',');
      list.push(it);
    });
    /* ours − truth of the chosen channel ((R+G+B)/3 by default) */
    function err(it) {
      var e = new Float32Array(n);
      for (var i = 0; i < n; i++) {
        if (it.nc === 1) e[i] = it.o[0][i] - it.t[0][i];
        else if (opt.ch === 'mean')
          e[i] = (it.o[0][i] + it.o[1][i] + it.o[2][i] - it.t[0][i] -
                  it.t[1][i] - it.t[2][i]) / 3;
        else e[i] = it.o[opt.ch][i] - it.t[opt.ch][i];
      }
      return [e];
    }
    function paint() {
      list.forEach(function (it) { it.e = err(it); });
      var all = quantile([].concat.apply([], list.map(function (it) {
        return it.o.concat(it.t);
      })), 0.995);
      var eall = quantile(list.map(function (it) { return it.e[0]; }),
                          0.995, true);
      list.forEach(function (it) {
        var s = opt.scale === 'all' ? all : quantile(it.o.concat(it.t), 0.995);
        var es = opt.scale === 'all' ? eall : quantile(it.e, 0.995, true);
        var kind = it.nc === 3 ? 'rgb' : 'grey';
        it.po.set(it.o, kind, s);
        it.pt.set(it.t, kind, s);
        it.pe.set(it.e, 'diverging', es,
                  (it.nc === 1 ? '' : opt.ch === 'mean' ? '(R+G+B)/3, '
                   : 'RGB'[opt.ch] + ' channel, ') + UNIT);
      });
    }
    select(ctl, 'scale', [['component', 'one per component (ours and ' +
                           'truth together)'], ['all', 'one for all']],
           function (v) { opt.scale = v; paint(); }).id = 'truth-scale';
    select(ctl, 'error of', [['mean', '(R+G+B)/3'], ['0', 'R'], ['1', 'G'],
                             ['2', 'B']],
           function (v) { opt.ch = v === 'mean' ? v : Number(v); paint(); })
      .id = 'truth-channel';
    zoomControls(ctl, view);
    paint();
    truthScores(tr.scores || {});
  }

  /* ---- section: hemisphere maps ---- */
  function Hemi(meta) {
    var dirs = meta.directions, rings = {};
    this.dirs = dirs;
    dirs.forEach(function (d) { (rings[d[0]] = rings[d[0]] || []).push(d[1]); });
    var th = Object.keys(rings).map(Number).sort(function (a, b) {
      return a - b;
    });
    this.cells = dirs.map(function (d) {
      var i = th.indexOf(d[0]);
      var lo = i > 0 ? (th[i - 1] + d[0]) / 2 : Math.max(0, d[0] - 0.5 *
                                                         ((th[1] || 1) - d[0]));
      var hi = i + 1 < th.length ? (th[i + 1] + d[0]) / 2
                                 : d[0] + (d[0] - lo);
      if (i === 0) lo = 0;
      var dp = 360 / rings[d[0]].length;
      return {lo: lo, hi: hi, p0: d[1] - dp / 2, p1: d[1] + dp / 2};
    });
    this.tmax = Math.max.apply(null, this.cells.map(function (c) {
      return c.hi;
    }));
  }
  /* draws one map on canvas c: values per direction, marker at dir sel */
  Hemi.prototype.draw = function (c, vals, kind, scale, sel) {
    var g = c.getContext('2d'), R = c.width / 2 - 28, cx = c.width / 2,
        cy = c.height / 2, self = this;
    g.clearRect(0, 0, c.width, c.height);
    this.cells.forEach(function (cell, i) {
      var rgb = colour(kind, vals[i], scale);
      g.fillStyle = isFinite(vals[i]) ? 'rgb(' + rgb.map(Math.round).join(',') +
                                        ')' : '#ccc';
      g.beginPath();
      var a0 = -cell.p0 * Math.PI / 180, a1 = -cell.p1 * Math.PI / 180;
      g.arc(cx, cy, R * cell.hi / self.tmax, a0, a1, true);
      g.arc(cx, cy, R * cell.lo / self.tmax, a1, a0, false);
      g.closePath();
      g.fill();
      g.strokeStyle = g.fillStyle; /* no seams between the cells */
      g.lineWidth = 1;
      g.stroke();
    });
    g.strokeStyle = 'rgba(255,255,255,0.6)';
    g.font = '11px sans-serif';
    g.textAlign = 'center';
    for (var t = 30; t <= this.tmax; t += 30) {
      g.beginPath();
      g.arc(cx, cy, R * t / this.tmax, 0, 2 * Math.PI);
      g.stroke();
    }
    /* θ labels with a white halo: readable on any colour */
    for (t = 30; t <= this.tmax; t += 30) {
      var lx = cx + R * t / this.tmax * 0.71 + 10,
          ly = cy - R * t / this.tmax * 0.71;
      g.lineWidth = 3;
      g.strokeStyle = '#fff';
      g.strokeText('θ ' + t + '°', lx, ly);
      g.fillStyle = '#000';
      g.fillText('θ ' + t + '°', lx, ly);
    }
    g.lineWidth = 1;
    g.fillStyle = '#222';
    [[0, 'φ 0°'], [90, '90°'], [180, '180°'], [270, '270°']].forEach(
      function (a) {
        var r = R + 14, x = cx + r * Math.cos(a[0] * Math.PI / 180),
            y = cy - r * Math.sin(a[0] * Math.PI / 180) + 4;
        g.fillText(a[1], x, y);
      });
    if (sel !== undefined && sel >= 0) {
      var d = this.dirs[sel], r = R * d[0] / this.tmax;
      g.strokeStyle = '#ff00ff';
      g.lineWidth = 2;
      g.beginPath();
      g.arc(cx + r * Math.cos(d[1] * Math.PI / 180),
            cy - r * Math.sin(d[1] * Math.PI / 180), 6, 0, 2 * Math.PI);
      g.stroke();
      g.lineWidth = 1;
    }
  };
  /* canvas event -> nearest direction index */
  Hemi.prototype.pick = function (c, e) {
    var b = c.getBoundingClientRect(), R = c.width / 2 - 28;
    var x = (e.clientX - b.left) * c.width / b.width - c.width / 2;
    var y = c.height / 2 - (e.clientY - b.top) * c.height / b.height;
    var best = -1, bd = Infinity, self = this;
    this.dirs.forEach(function (d, i) {
      var r = R * d[0] / self.tmax, dx = r * Math.cos(d[1] * Math.PI / 180) - x,
          dy = r * Math.sin(d[1] * Math.PI / 180) - y;
      if (dx * dx + dy * dy < bd) { bd = dx * dx + dy * dy; best = i; }
    });
    return best;
  };

  function hemiSection(meta, state) {
    var hm = meta.hemi, W = meta.image.w, H = meta.image.h;
    var nb = hm.w * hm.h, nd = meta.directions.length;
    var data = floats(OGM.data.hemi), dif = floats(OGM.data['hemi/diffuse']);
    var hemi = new Hemi(meta), box = document.getElementById('hemi-maps');
    var ctl = document.getElementById('hemi-controls');
    var info = el('p', 'note', null);
    info.id = 'hemi-region';
    ctl.parentNode.insertBefore(info, ctl);
    var maps = [];
    if (meta.image.input) maps.push(['measured', 'measured (R+G+B)/3']);
    maps.push(['bs', 'body-colour specular (R+G+B)/3'],
              ['ls', 'light-colour specular']);
    if (meta.image.input) maps.push(['res', 'residual: measured − all four']);
    maps.forEach(function (m) {
      var f = el('figure', 'panel', null, box);
      m.push(el('canvas', 'hemi', null, f));
      m[2].width = m[2].height = 340;
      m[2].id = 'hemi-' + m[0];
      el('figcaption', null, m[1], f);
      m.push(el('div', 'barbox', null, f));
      m[2].addEventListener('click', function (e) {
        if (state.relight) state.relight.select(hemi.pick(m[2], e));
      });
    });
    var difbox = el('p', 'note', null);
    ctl.parentNode.insertBefore(difbox, ctl);
    var opt = {scale: 'shared'};
    var means = {};
    /* block weights: pixels in each block (edge blocks are smaller) */
    function weight(b) {
      var bx = b % hm.w, by = Math.floor(b / hm.w);
      return (Math.min(W, (bx + 1) * hm.block) - bx * hm.block) *
             (Math.min(H, (by + 1) * hm.block) - by * hm.block);
    }
    function compute(r) {
      var sel = [], bw = 0;
      for (var b = 0; b < nb; b++) {
        var bx = b % hm.w, by = Math.floor(b / hm.w);
        if (bx >= r.b0x && bx < r.b1x && by >= r.b0y && by < r.b1y) {
          sel.push(b);
          bw += weight(b);
        }
      }
      var bd = 0, ld = 0;
      sel.forEach(function (b) {
        bd += dif[2 * b] * weight(b) / bw;
        ld += dif[2 * b + 1] * weight(b) / bw;
      });
      ['measured', 'bs', 'ls', 'res'].forEach(function (k) {
        means[k] = new Float32Array(nd);
      });
      for (var d = 0; d < nd; d++) {
        var s = [0, 0, 0];
        sel.forEach(function (b) {
          for (var k = 0; k < 3; k++)
            s[k] += data[(d * nb + b) * 3 + k] * weight(b) / bw;
        });
        means.measured[d] = s[0];
        means.bs[d] = s[1];
        means.ls[d] = s[2];
        means.res[d] = s[0] - bd - ld - s[1] - s[2];
      }
      difbox.textContent = 'Over this region: body-colour diffuse (R+G+B)/3 = ' +
        fmt(bd) + ', light-colour diffuse = ' + fmt(ld) + ' (' + UNIT +
        ', the same for every direction).';
    }
    function paint() {
      var pos = maps.filter(function (m) { return m[0] !== 'res'; });
      var shared = Math.max.apply(null, pos.map(function (m) {
        return quantile([means[m[0]]], 1);
      }));
      maps.forEach(function (m) {
        var res = m[0] === 'res';
        var s = res ? quantile([means.res], 1, true)
                    : opt.scale === 'shared' ? shared
                                            : quantile([means[m[0]]], 1);
        hemi.draw(m[2], means[m[0]], res ? 'diverging' : 'false', s,
                  state.dir);
        m[3].textContent = '';
        colourBar(m[3], res ? 'diverging' : 'false', s,
                  'region mean, ' + UNIT);
      });
    }
    function setRegion(p, q) {
      var r = {b0x: Math.floor(Math.min(p.x, q.x) / hm.block),
               b0y: Math.floor(Math.min(p.y, q.y) / hm.block),
               b1x: Math.ceil(Math.max(p.x, q.x) / hm.block),
               b1y: Math.ceil(Math.max(p.y, q.y) / hm.block)};
      r.b0x = Math.max(0, Math.min(hm.w - 1, r.b0x));
      r.b0y = Math.max(0, Math.min(hm.h - 1, r.b0y));
      r.b1x = Math.max(r.b0x + 1, Math.min(hm.w, r.b1x));
      r.b1y = Math.max(r.b0y + 1, Math.min(hm.h, r.b1y));
      var px = {x0: r.b0x * hm.block, y0: r.b0y * hm.block,
                x1: Math.min(W, r.b1x * hm.block),
                y1: Math.min(H, r.b1y * hm.block)};
      state.region = px;
      if (state.imageView) {
        state.imageView.region = px;
        state.imageView.redraw();
      }
      info.textContent = 'Region: x ' + px.x0 + '–' + (px.x1 - 1) + ', y ' +
        px.y0 + '–' + (px.y1 - 1) + ' (' + (px.x1 - px.x0) + ' × ' +
        (px.y1 - px.y0) + ' pixels; the selector snaps to blocks of ' +
        hm.block + ' × ' + hm.block + '). Select another in the component ' +
        'images with “drag selects region”.';
      compute(r);
      paint();
    }
    select(ctl, 'scale', [['shared', 'one scale for the maps'],
                          ['map', 'per map']],
           function (v) { opt.scale = v; paint(); }).id = 'hemi-scale';
    button(ctl, 'whole image', function () {
      setRegion({x: 0, y: 0}, {x: W, y: H});
    }).id = 'hemi-all';
    if (state.imageView) state.imageView.onRegion = setRegion;
    var a = meta.analysis && meta.analysis.fig6 && meta.analysis.fig6.region;
    if (a) setRegion({x: a.x, y: a.y}, {x: a.x + a.w, y: a.y + a.h});
    else setRegion({x: 0, y: 0}, {x: W, y: H});
    state.hemiPaint = paint;
    OGM.setRegion = function (x0, y0, x1, y1) {
      setRegion({x: x0, y: y0}, {x: x1, y: y1});
    };
    OGM.hemiMeans = means;
  }

  /* ---- section: relighting viewer ---- */
  function relightSection(meta, state) {
    var rl = meta.relight, n = rl.w * rl.h, dirs = meta.directions;
    var view = new View(), box = document.getElementById('relight-panels');
    var ctl = document.getElementById('relight-controls');
    var dif = floats(OGM.data['relight/diffuse']);
    var comps = {body_diffuse: planes(dif, n, 3, 0),
                 light_diffuse: planes(dif, n, 1, 3)};
    var use = {body_diffuse: true, light_diffuse: true, body_specular: true,
               light_specular: true};
    var ths = [];
    dirs.forEach(function (d) { if (ths.indexOf(d[0]) < 0) ths.push(d[0]); });
    ths.sort(function (a, b) { return a - b; });
    var thSel = select(ctl, 'θ', ths.map(function (t) {
      return [String(t), t + '°'];
    }), function () { fillPhi(); pick(); });
    thSel.id = 'relight-theta';
    var phSel = select(ctl, 'φ', [], function () { pick(); });
    phSel.id = 'relight-phi';
    function fillPhi(keep) {
      var t = Number(thSel.value);
      phSel.textContent = '';
      dirs.forEach(function (d) {
        if (d[0] === t) el('option', null, d[1] + '°', phSel).value =
          String(d[1]);
      });
      if (keep !== undefined) phSel.value = String(keep);
    }
    function pick() {
      var t = Number(thSel.value), p = Number(phSel.value);
      for (var i = 0; i < dirs.length; i++)
        if (dirs[i][0] === t && dirs[i][1] === p) return select_(i);
    }
    var scaleOpt = 'fixed';
    select(ctl, 'scale', [['fixed', 'as the component images'],
                          ['dir', 'this direction'],
                          ['image', 'per image']],
           function (v) { scaleOpt = v; paint(); }).id = 'relight-scale';
    zoomControls(ctl, view);
    var tog = el('div', 'controls', 'in the sum: ', ctl);
    COMPONENTS.forEach(function (c) {
      checkbox(tog, c[1], true, function (on) { use[c[0]] = on; paint(); })
        .id = 'use-' + c[0];
    });
    var res = el('p', 'note', 'Shown at ' + rl.w + ' × ' + rl.h + ' pixels' +
                 (rl.block > 1 ? ': means of ' + rl.block + ' × ' + rl.block +
                  ' pixel blocks of the ' + meta.image.w + ' × ' +
                  meta.image.h + ' images (the relighting files take ' +
                  fmt(rl.mb) + ' MB; ogm report --relight-size full or ' +
                  '--relight-budget MB for more)'
                  : ', full resolution (' + fmt(rl.mb) + ' MB of ' +
                  'relighting files, each loaded when first shown)') + '.',
                 ctl);
    res.id = 'relight-res';
    var file = el('p', 'dirinfo', null, ctl);
    file.id = 'relight-file';
    var list = [];
    if (rl.input) list.push(['measured', 'measured reflectance']);
    list.push(['sum', 'sum of the ticked components']);
    if (rl.input) list.push(['residual', 'residual: measured − sum']);
    COMPONENTS.forEach(function (c) { list.push([c[0], c[1]]); });
    list.forEach(function (it) {
      it.push(new Panel(box, it[1], view, rl.w, rl.h));
      it[2].canvas.id = 'relight-' + it[0];
    });
    var cur = -1;
    function paint() {
      if (cur < 0) return;
      var sum = [new Float32Array(n), new Float32Array(n), new Float32Array(n)];
      COMPONENTS.forEach(function (c) {
        if (!use[c[0]]) return;
        var p = comps[c[0]];
        for (var k = 0; k < 3; k++) {
          var src = p[p.length === 3 ? k : 0];
          for (var i = 0; i < n; i++) sum[k][i] += src[i];
        }
      });
      comps.sum = sum;
      if (comps.measured) {
        comps.residual = [0, 1, 2].map(function (k) {
          var r = new Float32Array(n);
          for (var i = 0; i < n; i++) r[i] = comps.measured[k][i] - sum[k][i];
          return r;
        });
        /* the residual as one grey quantity: (R+G+B)/3 */
        var m = new Float32Array(n);
        for (var i = 0; i < n; i++)
          m[i] = (comps.residual[0][i] + comps.residual[1][i] +
                  comps.residual[2][i]) / 3;
        comps.residualY = [m];
      }
      var pos = list.filter(function (it) { return it[0] !== 'residual'; });
      var dirScale = quantile([].concat.apply([], pos.map(function (it) {
        return comps[it[0]];
      })), 0.995);
      pos.forEach(function (it) {
        var pl = comps[it[0]];
        var s = scaleOpt === 'fixed' ? state.imageScale
              : scaleOpt === 'dir' ? dirScale : quantile(pl, 0.995);
        it[2].set(pl, pl.length === 3 ? 'rgb' : 'grey', s);
      });
      if (comps.residualY) {
        var r = list.filter(function (it) { return it[0] === 'residual'; })[0];
        r[2].set(comps.residualY, 'diverging',
                 quantile(comps.residualY, 0.995, true),
                 '(R+G+B)/3, ' + UNIT);
      }
    }
    function select_(i) {
      var d = dirs[i];
      thSel.value = String(d[0]);
      fillPhi(d[1]);
      file.textContent = 'loading ' + d[2] + ' …';
      return load('relight/' + i, 'data/relight/d' + String(i).padStart(4, '0') +
                  '.js').then(function (v) {
        var a = floats(v), k = 0;
        if (rl.input) { comps.measured = planes(a, n, 3, 0); k = 3; }
        comps.body_specular = planes(a, n, 3, k);
        comps.light_specular = planes(a, n, 1, k + 3);
        cur = i;
        state.dir = i;
        paint();
        var mi = comps.measured ? comps.measured.map(mean) : null;
        file.textContent = d[2] + ': θ = ' + d[0] + '°, φ = ' + d[1] + '°' +
          (mi ? '; image mean measured R, G, B = ' + mi.map(fmt).join(', ')
              : '');
        file.dataset.dir = String(i);
        file.dataset.file = d[2];
        file.dataset.meanMeasured = mi ? mi.join(',') : '';
        file.dataset.meanBodySpecular = comps.body_specular.map(mean).join(',');
        file.dataset.meanLightSpecular = String(mean(comps.light_specular[0]));
        if (state.hemiPaint) state.hemiPaint();
      }).catch(function (e) { fail(e.message); });
    }
    state.relight = {select: select_};
    OGM.relight = select_;
    return select_(meta.panel);
  }

  /* ---- the paper's figures (Chart.js) ---- */
  var BLUE = '#1f77b4', ORANGE = '#d62728', GREY = '#555';

  function axes(xt, yt, ylog) {
    return {x: {type: 'linear', title: {display: true, text: xt}},
            y: {type: ylog ? 'logarithmic' : 'linear',
                title: {display: true, text: yt}}};
  }

  function chart(id, datasets, scales, extra) {
    var c = document.getElementById(id);
    var o = {type: 'scatter', data: {datasets: datasets},
             options: {animation: false, responsive: true,
                       maintainAspectRatio: false, scales: scales,
                       plugins: {legend: {position: 'top'}},
                       elements: {point: {radius: 0}}}};
    if (extra) extra(o.options);
    return new Chart(c, o);
  }

  function fig6(a) {
    var f = a.fig6, r = f.region;
    chart('fig6', [
      {label: 'light-colour specular', showLine: true, borderColor: BLUE,
       backgroundColor: BLUE,
       data: f.rows.map(function (x) { return {x: x[0], y: x[1]}; })},
      {label: 'body-colour specular (R+G+B)/3', showLine: true,
       borderColor: ORANGE, backgroundColor: ORANGE,
       data: f.rows.map(function (x) { return {x: x[0], y: x[2]}; })}],
      axes('θi (°), φi = ' + f.phi_deg + '°', UNIT), function (o) {
        o.plugins.title = {display: true, text: 'region ' + r.w + ' × ' + r.h +
                           ' at (' + r.x + ', ' + r.y + ')'};
      });
  }

  function quant(sorted, q) {
    var x = q * (sorted.length - 1), i = Math.floor(x), f = x - i;
    return i + 1 < sorted.length ? sorted[i] * (1 - f) + sorted[i + 1] * f
                                 : sorted[i];
  }

  function fig7(meta) {
    var lines = (meta.fig7_csv || '').split('\n').slice(1), by = {}, px = {};
    lines.forEach(function (l) {
      var v = l.split(',').map(Number);
      if (v.length < 5 || !isFinite(v[2])) return;
      (by[v[2]] = by[v[2]] || [[], []]);
      by[v[2]][0].push(v[3]);
      by[v[2]][1].push(v[4]);
      var key = v[0] + ',' + v[1];
      (px[key] = px[key] || [[], []]);
      px[key][0].push({x: v[2], y: v[3]});
      px[key][1].push({x: v[2], y: v[4]});
    });
    var th = Object.keys(by).map(Number).sort(function (a, b) { return a - b; });
    function band(k, q) {
      return th.map(function (t) {
        var s = by[t][k].slice().sort(function (a, b) { return a - b; });
        return {x: t, y: quant(s, q)};
      });
    }
    var ds = [];
    [[1, ORANGE, 'body-colour specular'], [0, BLUE, 'light-colour specular']]
      .forEach(function (c) {
        ds.push({label: c[2] + ' 10 %', showLine: true, borderWidth: 0,
                 borderColor: c[1] + '00', data: band(c[0], 0.1), fill: false});
        ds.push({label: c[2] + ' 10–90 %', showLine: true, borderWidth: 0,
                 borderColor: c[1] + '00', backgroundColor: c[1] + '40',
                 data: band(c[0], 0.9), fill: '-1'});
        ds.push({label: c[2] + ' median', showLine: true, borderColor: c[1],
                 backgroundColor: c[1], data: band(c[0], 0.5)});
      });
    var ch = chart('fig7', ds, axes('θi (°)', UNIT), function (o) {
      o.plugins.legend.labels = {filter: function (it) {
        return !/ 10 %$/.test(it.text) && !/^pixel/.test(it.text);
      }};
    });
    var pixels = [];
    Object.keys(px).forEach(function (k) {
      pixels.push({label: 'pixel ' + k + ' body', showLine: true,
                   borderColor: ORANGE + '30', borderWidth: 1, data: px[k][1]});
      pixels.push({label: 'pixel ' + k + ' light', showLine: true,
                   borderColor: BLUE + '30', borderWidth: 1, data: px[k][0]});
    });
    var ctl = el('div', 'controls', null,
                 document.getElementById('fig7').closest('figure'));
    checkbox(ctl, 'Fig. 7: show the ' + Object.keys(px).length +
             ' individual pixels', false, function (on) {
      ch.data.datasets = on ? ds.concat(pixels) : ds;
      ch.update();
    }).id = 'fig7-pixels';
  }

  function fig3(a, part, id, colour_) {
    var f = a.fig3[part], n = f.counts.length;
    var w = (f.bin_hi - f.bin_lo) / n, floor = 0.7, top = 1;
    var pts = [];
    f.counts.forEach(function (c, i) {
      var y = c > 0 ? c : floor;
      top = Math.max(top, c);
      pts.push({x: f.bin_lo + i * w, y: y}, {x: f.bin_lo + (i + 1) * w, y: y});
    });
    /* legend swatches as lines (a dashed box read as a bar) */
    function vline(x, label, col, dash) {
      return {label: label, showLine: true, borderColor: col,
              backgroundColor: col, borderDash: dash, borderWidth: 2,
              pointStyle: 'line', data: [{x: x, y: floor}, {x: x, y: top * 2}]};
    }
    chart(id, [
      {label: 'pixel (' + a.fig3.x + ', ' + a.fig3.y + '): ' +
              (f.n_diffuse) + ' of ' + f.counts.reduce(function (s, c) {
                return s + c;
              }, 0) + ' directions diffuse',
       showLine: true, borderColor: colour_, backgroundColor: colour_ + '55',
       pointStyle: 'rect', fill: 'start', data: pts},
      vline(f.center, 'µ = ' + fmt(f.center), GREY, [4, 3]),
      vline(f.threshold, 'threshold ' + a.fig3.threshold + ' (k = ' + a.fig3.k +
            ') = ' + fmt(f.threshold), '#000', [])],
      axes('channel sum (' + UNIT + ')', 'count (log scale)', true),
      function (o) {
        o.plugins.legend.labels = {usePointStyle: true};
        o.scales.y.min = floor;
        o.scales.y.ticks = {callback: function (v) {
          return [1, 10, 100, 1000, 10000, 100000].indexOf(v) >= 0 ? String(v)
                                                                 : '';
        }};
      });
  }

  function figures(meta) {
    var a = meta.analysis;
    if (typeof Chart === 'undefined') return fail('Chart.js did not load');
    if (!a) return fail('no analysis data');
    fig6(a);
    fig7(meta);
    fig3(a, 'body', 'fig3_body', ORANGE);
    fig3(a, 'light', 'fig3_light', BLUE);
  }

  /* ---- polarization and truth: the error maps of `ogm evaluate` ---- */
  var MAPS = {
    diffuse_error: 'diffuse: ours − polarized',
    specular_error: 'specular: ours − polarized',
    specular_rmse: 'specular: RMSE over directions, ours vs polarized',
    truth_diffuse_error_ours: 'diffuse: ours − truth',
    truth_diffuse_error_pol: 'diffuse: polarized − truth'};

  function mapsSection(meta) {
    var box = document.getElementById('map-panels');
    if (!box || !meta.maps || !meta.maps.length) return;
    var view = new View();
    zoomControls(document.getElementById('map-controls'), view);
    var list = meta.maps.map(function (m) {
      var a = floats(OGM.data['full/map_' + m.name]), n = m.w * m.h;
      var y = new Float32Array(n);
      for (var i = 0; i < n; i++) {
        var s = 0;
        for (var k = 0; k < m.channels; k++) s += a[k * n + i];
        y[i] = s / m.channels;
      }
      var p = new Panel(box, MAPS[m.name] || m.name, view, m.w, m.h);
      p.canvas.id = 'map-' + m.name;
      return [m, p, y];
    });
    /* one scale for the signed errors, one for the RMSE */
    var err = list.filter(function (l) { return !/rmse/.test(l[0].name); });
    var es = quantile(err.map(function (l) { return l[2]; }), 0.995, true);
    list.forEach(function (l) {
      var rmse = /rmse/.test(l[0].name);
      l[1].set([l[2]], rmse ? 'false' : 'diverging',
               rmse ? quantile([l[2]], 0.995) : es, '(R+G+B)/3, ' + UNIT);
    });
  }

  window.addEventListener('load', function () {
    var meta = OGM.data.meta, state = {};
    if (!meta) return fail('data/meta.js did not load');
    try {
      imagesSection(meta, state);
      truthSection(meta, state);
      hemiSection(meta, state);
      figures(meta);
      mapsSection(meta);
    } catch (e) {
      fail(e && e.stack ? e.stack : e);
    }
    relightSection(meta, state).then(function () {
      OGM.ready = true;
      var s = document.getElementById('report-status');
      if (s && !OGM.errors.length) s.textContent = '';
    });
  });
})();
