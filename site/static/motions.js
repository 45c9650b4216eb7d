/* The motion list with JavaScript: query box, text filter, facets, sort and paging over the
 * compact index (window.MOTIONDB_INDEX). Without JavaScript the static pages remain. */
(function () {
  "use strict";
  var index = window.MOTIONDB_INDEX;
  if (!index || !window.MotionQuery) return;
  var PAGE = 50;
  var form = document.getElementById("search");
  var qBox = document.getElementById("q"), textBox = document.getElementById("text");
  var sortBox = document.getElementById("sort"), errorBox = document.getElementById("query-error");
  var facetsBox = document.getElementById("facets"), list = document.getElementById("dynamic-list");
  var tree = index.tree = new window.MotionQuery.TreeIndex(index.nodes);
  var state = { page: 0, checked: {} };

  function el(tag, attrs, children) {
    var node = document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) {
      if (k === "text") node.textContent = attrs[k]; else node.setAttribute(k, attrs[k]);
    });
    (children || []).forEach(function (c) { node.appendChild(c); });
    return node;
  }

  /* Facet keys of a motion; tags count for the node and every node above it. */
  function facetValues(m) {
    var nodes = {};
    m.t.forEach(function (t) { for (var n = t; n >= 0; n = tree.parents[n]) nodes[n] = true; });
    var values = Object.keys(nodes).map(function (n) { return "tag:" + n; });
    m.s.forEach(function (s) { values.push("subject:" + s); });
    m.o.forEach(function (o) { values.push("object:" + o); });
    if (m.v) values.push("has:video");
    if (m.f) values.push("has:force");
    if (m.m) values.push("has:imu");
    return values;
  }

  function buildFacets() {
    var counts = {};
    index.motions.forEach(function (m) {
      facetValues(m).forEach(function (v) { counts[v] = (counts[v] || 0) + 1; });
    });
    var groups = { tag: [], subject: [], object: [], has: [] };
    Object.keys(counts).sort().forEach(function (key) {
      var group = key.slice(0, key.indexOf(":"));
      groups[group].push(key);
    });
    groups.tag.sort(function (a, b) { return +a.slice(4) - +b.slice(4); });
    Object.keys(groups).forEach(function (group) {
      if (!groups[group].length) return;
      var box = el("fieldset", { "class": "facet" }, [el("legend", { text: group })]);
      groups[group].forEach(function (key) {
        var value = key.slice(group.length + 1);
        var label = group === "tag" ? tree.paths[+value] : value;
        var input = el("input", { type: "checkbox", value: key, "data-facet": key });
        input.addEventListener("change", function () {
          if (input.checked) state.checked[key] = true; else delete state.checked[key];
          state.page = 0;
          render();
        });
        box.appendChild(el("label", { title: label }, [input,
          document.createTextNode(" " + (group === "tag" ? tree.labels[+value] : value) + " (" + counts[key] + ")")]));
      });
      facetsBox.appendChild(box);
    });
  }

  function selected() {
    var ids = null;
    errorBox.textContent = "";
    if (qBox.value.trim()) {
      try {
        ids = {};
        window.MotionQuery.run(qBox.value, index).forEach(function (id) { ids[id] = true; });
      } catch (e) {
        errorBox.textContent = e.message;
        return [];
      }
    }
    var text = textBox.value.trim().toLowerCase();
    var byGroup = {};
    Object.keys(state.checked).forEach(function (key) {
      var group = key.slice(0, key.indexOf(":"));
      (byGroup[group] = byGroup[group] || []).push(key);
    });
    return index.motions.filter(function (m) {
      if (ids && !ids[m.id]) return false;
      if (text && (m.id + " " + m.c).toLowerCase().indexOf(text) < 0) return false;
      var values = facetValues(m);
      return Object.keys(byGroup).every(function (group) {
        return byGroup[group].some(function (key) { return values.indexOf(key) >= 0; });
      });
    });
  }

  function sorted(motions) {
    var key = sortBox.value;
    var value = {
      id: function (m) { return m.id; },
      duration: function (m) { return m.d === null ? Infinity : m.d; },
      error: function (m) { return m.e === null ? Infinity : m.e; },
      date: function (m) { return m.dt; }
    }[key];
    return motions.slice().sort(function (a, b) {
      var x = value(a), y = value(b);
      return x < y ? -1 : x > y ? 1 : a.id < b.id ? -1 : a.id > b.id ? 1 : 0;
    });
  }

  function row(m) {
    var link = el("a", { href: "motion/" + m.id + ".html", text: m.id });
    var tags = el("td");
    m.t.forEach(function (t) {
      tags.appendChild(el("a", { "class": "tag", href: "tag/" + index.nodes[t][0] + ".html", title: tree.paths[t], text: tree.labels[t] }));
      tags.appendChild(document.createTextNode(" "));
    });
    return el("tr", {}, [
      el("td", {}, [link]),
      el("td", { "class": "num", text: m.d === null ? "—" : m.d.toFixed(1) }),
      el("td", { text: m.s.join(" ") }),
      el("td", { text: m.o.join(" ") }),
      tags,
      el("td", { text: (m.v ? "video " : "") + (m.f ? "force " : "") + (m.m ? "IMU" : "") }),
      el("td", { "class": "num", text: m.e === null ? "—" : (m.e * 1000).toFixed(2) })
    ]);
  }

  function render() {
    var motions = sorted(selected());
    var pages = Math.max(1, Math.ceil(motions.length / PAGE));
    state.page = Math.min(state.page, pages - 1);
    list.textContent = "";
    list.appendChild(el("p", { id: "result-count", text: motions.length + " motions" + (pages > 1 ? ", page " + (state.page + 1) + " of " + pages : "") }));
    var head = el("tr", {}, ["motion", "duration (s)", "subjects", "objects", "tags", "data", "marker error (mm)"]
      .map(function (h) { return el("th", { text: h }); }));
    var body = el("tbody", {}, motions.slice(state.page * PAGE, (state.page + 1) * PAGE).map(row));
    list.appendChild(el("table", { "class": "motions", id: "results" }, [el("thead", {}, [head]), body]));
    var nav = el("nav", { "class": "pages" });
    for (var p = 0; p < pages; p++) {
      var button = el("button", { type: "button", text: String(p + 1) });
      if (p === state.page) button.setAttribute("aria-current", "page");
      button.addEventListener("click", (function (page) { return function () { state.page = page; render(); }; })(p));
      nav.appendChild(button);
    }
    list.appendChild(nav);
  }

  var params = new URLSearchParams(window.location.search);
  qBox.value = params.get("q") || "";
  textBox.value = params.get("text") || "";
  form.hidden = false;
  document.getElementById("static-list").hidden = true;
  buildFacets();
  form.addEventListener("submit", function (event) { event.preventDefault(); state.page = 0; render(); });
  [qBox, textBox].forEach(function (box) { box.addEventListener("input", function () { state.page = 0; render(); }); });
  sortBox.addEventListener("change", render);
  render();
})();
