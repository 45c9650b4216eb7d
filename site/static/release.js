/* The current release, read from ../release/release.js (window.MOTIONDB_RELEASE, written by
 * `snakemake release`, see motiondb/release.py) when the page is opened: the site is built
 * before the release and never goes stale. Without a release or JavaScript the page keeps its
 * static text. All values are inserted as text, never as HTML. */
(function () {
  "use strict";
  var release = window.MOTIONDB_RELEASE;
  if (!release || !Array.isArray(release.archives)) {
    return;
  }

  function element(tag, text, className) {
    var node = document.createElement(tag);
    if (text !== undefined) {
      node.textContent = String(text);
    }
    if (className) {
      node.className = className;
    }
    return node;
  }

  function bytes(n) {
    var units = ["B", "kB", "MB", "GB", "TB"];
    var value = Number(n);
    var unit = 0;
    while (value >= 1000 && unit < units.length - 1) {
      value /= 1000;
      unit += 1;
    }
    return (unit ? value.toFixed(1) : String(value)) + " " + units[unit];
  }

  function facts() {
    var keys = ["name", "version", "date", "license"];
    return keys.filter(function (k) { return release[k] !== undefined; })
      .map(function (k) { return k + ": " + release[k]; }).join("; ");
  }

  var summary = document.getElementById("release-summary");
  if (summary) {
    var line = element("p", facts() + " — " + release.archives.length + " archives, ");
    var total = release.archives.reduce(function (s, a) { return s + Number(a.bytes || 0); }, 0);
    line.appendChild(document.createTextNode(bytes(total) + "; "));
    var link = element("a", "downloads");
    link.href = "downloads.html";  // the summary is on the home page, beside it
    line.appendChild(link);
    summary.replaceChildren(line);
  }

  var target = document.getElementById("release");
  if (!target) {
    return;
  }
  var folder = target.getAttribute("data-folder");
  var table = element("table", undefined, "files");
  var head = element("tr");
  ["archive", "kind", "motions", "size", "SHA-256"].forEach(function (h) {
    head.appendChild(element("th", h));
  });
  table.appendChild(element("thead")).appendChild(head);
  var body = table.appendChild(element("tbody"));
  release.archives.forEach(function (a) {
    var row = element("tr");
    var cell = element("td");
    var anchor = element("a", a.file);
    anchor.href = folder + encodeURIComponent(a.file);
    cell.appendChild(anchor);
    row.appendChild(cell);
    row.appendChild(element("td", a.kind + (a.part ? " " + a.part : "")));
    row.appendChild(element("td", (a.motions || []).length, "num"));
    row.appendChild(element("td", bytes(a.bytes), "num"));
    row.appendChild(element("td", a.sha256, "hash"));
    body.appendChild(row);
  });
  var nodes = [element("p", facts()), table];
  if (release.sha256sums) {
    nodes.push(element("h3", "SHA256SUMS"), element("pre", release.sha256sums));
  }
  var index = element("a", "release.json");
  index.href = folder + "release.json";
  var described = element("p", "Machine-readable description: ");
  described.appendChild(index);
  nodes.push(described);
  target.replaceChildren.apply(target, nodes);
})();
