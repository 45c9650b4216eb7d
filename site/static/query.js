/* MotionDB tag query language, evaluated in the browser against the compact site index
 * (window.MOTIONDB_INDEX). The reference is the module docstring of motiondb/db/query.py: the same
 * grammar (OR < AND < NOT, parentheses, quoted tags), the same tag resolution
 * (motiondb.taxonomy.Tree.resolve: full path, path suffix, label or synonym) and the same facets
 * (sex, age, height, mass, subjects, object, has, institution, project, duration, error) with
 * the same rules: subject facets hold for one subject, a missing value never matches.
 * The same limits too: MAX_QUERY_LENGTH characters (code points), MAX_DEPTH levels of "(" and
 * NOT, MAX_FACETS distinct facet tests, no control, format (bidirectional marks) or lone
 * surrogate characters; AND and OR keep flat operand lists, so no query can exhaust the stack.
 * tests/test_site.py and tests/test_query_hostile.py check that both give the same motions.
 */
(function () {
  "use strict";

  var MAX_QUERY_LENGTH = 100000, MAX_DEPTH = 32, MAX_FACETS = 100;
  var FORBIDDEN = /(?![\t\n\v\f\r])[\p{Cc}\p{Cf}\p{Cs}]/u;

  /* motiondb.db.query.fold: whitespace collapsed, case folded (str.casefold through upper and lower
   * case, final sigma as sigma). */
  function fold(text) {
    return text.split(/\s+/).filter(Boolean).join(" ").toUpperCase().toLowerCase().replace(/\u03c2/g, "\u03c3");
  }

  function QueryError(message) {
    this.name = "QueryError";
    this.message = message;
  }
  QueryError.prototype = Object.create(Error.prototype);

  function TreeIndex(nodes) {
    this.ids = nodes.map(function (n) { return n[0]; });
    this.labels = nodes.map(function (n) { return n[1]; });
    this.parents = nodes.map(function (n) { return n[2]; });
    this.synonyms = nodes.map(function (n) { return n[3]; });
    this.paths = [];
    this.depths = [];
    this.byPath = {};
    this.byName = {};
    this.children = nodes.map(function () { return []; });
    for (var i = 0; i < nodes.length; i++) {
      var p = this.parents[i];
      this.paths.push(p < 0 ? this.labels[i] : this.paths[p] + "/" + this.labels[i]);
      this.depths.push(p < 0 ? 0 : this.depths[p] + 1);
      if (p >= 0) this.children[p].push(i);
      this.byPath[fold(this.paths[i])] = i;
      this._name(fold(this.labels[i]), i, true);
      for (var s = 0; s < this.synonyms[i].length; s++) this._name(fold(this.synonyms[i][s]), i, false);
    }
  }
  TreeIndex.prototype._name = function (key, i, isLabel) {
    (this.byName[key] = this.byName[key] || []).push([i, isLabel]);
  };
  TreeIndex.prototype.nameMatch = function (i, segment) {
    if (fold(this.labels[i]) === segment) return true;
    for (var s = 0; s < this.synonyms[i].length; s++) if (fold(this.synonyms[i][s]) === segment) return false;
    return null;
  };
  /* Index of the one node a term names (see Tree.resolve); throws QueryError. */
  TreeIndex.prototype.resolve = function (term) {
    var anchored = term.trim().charAt(0) === "/";
    var segments = term.split("/").map(fold).filter(Boolean);
    if (!segments.length) throw new QueryError("empty term");
    var exact = this.byPath[segments.join("/")];
    if (exact !== undefined) return exact;
    var found = [];
    var candidates = this.byName[segments[segments.length - 1]] || [];
    for (var c = 0; c < candidates.length; c++) {
      var node = candidates[c][0], labelsOnly = candidates[c][1];
      if (anchored && this.depths[node] !== segments.length - 1) continue;
      var current = this.parents[node], ok = true;
      for (var k = segments.length - 2; k >= 0; k--) {
        if (current < 0) { ok = false; break; }
        var hit = this.nameMatch(current, segments[k]);
        if (hit === null) { ok = false; break; }
        labelsOnly = labelsOnly && hit;
        current = this.parents[current];
      }
      if (ok) found.push([node, labelsOnly]);
    }
    var byLabel = found.filter(function (f) { return f[1]; });
    var chosen = (byLabel.length ? byLabel : found).map(function (f) { return f[0]; });
    if (chosen.length === 1) return chosen[0];
    var self = this;
    if (chosen.length) {
      throw new QueryError("term '" + term + "' is ambiguous: matches " + chosen.sort(function (a, b) { return a - b; })
        .map(function (i) { return self.paths[i]; }).join(", ") + "; write more of the path to pick one");
    }
    throw new QueryError("term '" + term + "': no node matches");
  };
  TreeIndex.prototype.below = function (i) {
    var out = {}, stack = [i];
    while (stack.length) {
      var n = stack.pop();
      out[n] = true;
      stack.push.apply(stack, this.children[n]);
    }
    return out;
  };

  var OPERATORS = ["<=", ">=", "<", ">", "=", ":"];
  var NUMBER = /^-?[0-9]+(\.[0-9]+)?$/;
  /* name: [kind, scope, index field or choices] as motiondb.db.query.FACETS */
  var FACETS = {
    sex: ["choice", "subject", ["female", "male", "other", "unknown"]],
    age: ["number", "subject", 1], height: ["number", "subject", 2], mass: ["number", "subject", 3],
    subjects: ["number", "motion", "n"], object: ["text", "object"],
    has: ["choice", "motion", ["force", "imu", "video"]],
    institution: ["text", "motion", "i"], project: ["text", "motion", "p"],
    duration: ["number", "motion", "d"], error: ["number", "motion", "e"]
  };
  var HAS = { video: "v", force: "f", imu: "m" };

  function quoted(text, start) {
    var close = text.indexOf('"', start + 1);
    if (close < 0) throw new QueryError('unterminated quoted string: add the closing "');
    if (!text.slice(start + 1, close).trim()) throw new QueryError("empty quoted string");
    return [text.slice(start + 1, close), close + 1];
  }

  /* Length in code points (as Python counts), not UTF-16 units: a surrogate pair is one. */
  function codePoints(text) {
    return text.length - (text.match(/[\uD800-\uDBFF][\uDC00-\uDFFF]/g) || []).length;
  }

  function tokenize(text) {
    if (text.length > MAX_QUERY_LENGTH) {
      var length = codePoints(text);
      if (length > MAX_QUERY_LENGTH) throw new QueryError("the query is " + length + " characters long; the limit is " + MAX_QUERY_LENGTH);
    }
    var bad = FORBIDDEN.exec(text);
    if (bad) {
      var code = bad[0].codePointAt(0).toString(16).toUpperCase();
      throw new QueryError("the query contains a control, format or lone surrogate character, U+" + "0000".slice(code.length) + code + ": delete it");
    }
    var tokens = [], i = 0, n = text.length;
    while (i < n) {
      var ch = text.charAt(i);
      if (/\s/.test(ch)) { i++; continue; }
      if (ch === "(" || ch === ")") { tokens.push({ kind: ch, text: ch, pos: i }); i++; continue; }
      if (ch === '"') {
        var q = quoted(text, i);
        tokens.push({ kind: "TAG", text: q[0], pos: i });
        i = q[1];
        continue;
      }
      var start = i;
      while (i < n && !/\s/.test(text.charAt(i)) && '()"'.indexOf(text.charAt(i)) < 0) i++;
      var word = text.slice(start, i), upper = word.toUpperCase();
      if (upper === "AND" || upper === "OR" || upper === "NOT") { tokens.push({ kind: upper, text: word, pos: start }); continue; }
      var found = word.search(/[:<>=]/);
      if (found < 0) { tokens.push({ kind: "TAG", text: word, pos: start }); continue; }
      var rest = word.slice(found), op = OPERATORS.filter(function (o) { return rest.indexOf(o) === 0; })[0];
      var value = rest.slice(op.length);
      if (op === ":" && !value && i < n && text.charAt(i) === '"') {
        var qv = quoted(text, i);
        value = qv[0];
        i = qv[1];
      }
      tokens.push({ kind: "FACET", text: text.slice(start, i), pos: start, name: word.slice(0, found).toLowerCase(), op: op, value: value });
    }
    return tokens;
  }

  function facetKey(expr) {
    return JSON.stringify([expr.name, expr.cmp, expr.values.map(function (v) { return typeof v === "string" ? fold(v) : v; })]);
  }

  function numberValue(name, op, value) {
    function number(t) {
      if (!NUMBER.test(t)) throw new QueryError("facet '" + name + "' needs a number, got '" + t + "'");
      return parseFloat(t);
    }
    if (op !== ":") return [op, [number(value)]];
    if (value.indexOf("..") < 0) return ["=", [number(value)]];
    var cut = value.indexOf(".."), low = value.slice(0, cut), high = value.slice(cut + 2);
    if (!low && !high) throw new QueryError("a range needs at least one end");
    if (!low) return ["<=", [number(high)]];
    if (!high) return [">=", [number(low)]];
    var lo = number(low), hi = number(high);
    if (lo > hi) throw new QueryError("empty range: " + low + " is greater than " + high);
    return ["between", [lo, hi]];
  }

  function facet(token) {
    var spec = FACETS[token.name];
    if (!spec) throw new QueryError("unknown facet '" + token.name + "'");
    if (spec[0] === "number") {
      var parsed = numberValue(token.name, token.op, token.value);
      return { op: "facet", name: token.name, cmp: parsed[0], values: parsed[1] };
    }
    if (token.op !== ":") throw new QueryError("facet '" + token.name + "' takes ':', not '" + token.op + "'");
    if (!token.value.trim()) throw new QueryError("facet '" + token.name + "' needs a value after ':'");
    if (spec[0] === "choice") {
      var chosen = fold(token.value);
      if (spec[2].indexOf(chosen) < 0) throw new QueryError(token.name + ":" + token.value + " is not a value of '" + token.name + "'");
      return { op: "facet", name: token.name, cmp: "=", values: [chosen] };
    }
    if (token.name === "object" && fold(token.value) === "any") return { op: "facet", name: "object", cmp: "any", values: [] };
    return { op: "facet", name: token.name, cmp: "=", values: [token.value.trim()] };
  }

  /* The parse tree: {op: "or" | "and", args: [...]}, {op: "not", a}, {op: "tag", node} or a
   * facet; the recursion is bounded by MAX_DEPTH. */
  function parse(text, tree) {
    var tokens = tokenize(text), at = 0, depth = 0, facets = {}, nFacets = 0;
    function peek() { return tokens[at]; }
    function fail(message) { throw new QueryError(message); }
    function unexpected(token) {
      if (token.kind === ")") fail("unmatched ')'");
      fail("expected AND or OR before '" + token.text + "': two terms need an operator between them");
    }
    function openLevel() {
      if (++depth > MAX_DEPTH) fail("the query nests more than " + MAX_DEPTH + " levels deep (each '(' and each NOT opens one): simplify it");
    }
    function chain(op, keyword, next) {
      var args = [next()];
      while (peek() && peek().kind === keyword) { at++; args.push(next()); }
      return args.length === 1 ? args[0] : { op: op, args: args };
    }
    function orExpr() { return chain("or", "OR", andExpr); }
    function andExpr() { return chain("and", "AND", notExpr); }
    function notExpr() {
      if (peek() && peek().kind === "NOT") {
        openLevel();
        at++;
        var operand = notExpr();
        depth--;
        return { op: "not", a: operand };
      }
      return primary();
    }
    function counted(expr) {
      if (expr.name === "has") return expr;
      var key = facetKey(expr);
      if (!facets[key]) { facets[key] = true; nFacets++; }
      if (nFacets > MAX_FACETS) fail("the query tests more than " + MAX_FACETS + " different facets (a facet repeated with the same value counts once): split it");
      return expr;
    }
    function primary() {
      var token = peek();
      if (!token) fail("the query ends after '" + tokens[tokens.length - 1].text + "': expected a tag, a facet or '('");
      if (token.kind === "AND" || token.kind === "OR" || token.kind === ")") fail("expected a tag, a facet or '(' but found '" + token.text + "'");
      at++;
      if (token.kind === "(") {
        openLevel();
        var inner = orExpr(), close = peek();
        if (!close) fail("'(' is never closed: add ')'");
        if (close.kind !== ")") unexpected(close);
        at++;
        depth--;
        return inner;
      }
      if (token.kind === "FACET") return counted(facet(token));
      return { op: "tag", node: tree.resolve(token.text) };
    }
    if (!tokens.length) fail("empty query: write a tag, a facet or an expression");
    var expr = orExpr();
    if (at < tokens.length) unexpected(tokens[at]);
    return expr;
  }

  function compare(value, cmp, values) {
    if (value === null || value === undefined) return false;
    switch (cmp) {
      case "=": return value === values[0];
      case "<": return value < values[0];
      case "<=": return value <= values[0];
      case ">": return value > values[0];
      case ">=": return value >= values[0];
      default: return value >= values[0] && value <= values[1];
    }
  }

  function facetMatcher(expr, index) {
    var spec = FACETS[expr.name], wanted = fold(expr.values[0] + "");
    function same(text) { return text !== null && text !== undefined && fold(text) === wanted; }
    if (expr.name === "has") return function (m) { return m[HAS[wanted]] === 1; };
    if (expr.name === "sex") {
      return function (m) { return m.s.some(function (s) { var p = index.subjects[s]; return p && same(p[0]); }); };
    }
    if (spec[1] === "subject") {
      return function (m) { return m.s.some(function (s) { var p = index.subjects[s]; return p && compare(p[spec[2]], expr.cmp, expr.values); }); };
    }
    if (expr.name === "object") {
      if (expr.cmp === "any") return function (m) { return m.o.length > 0; };
      return function (m) { return m.o.some(function (o) { return same(o) || same(index.objects[o]); }); };
    }
    if (spec[0] === "text") {
      var names = expr.name === "institution" ? index.institutions : index.projects;
      return function (m) { var id = m[spec[2]]; return same(id) || (id !== null && same(names[id])); };
    }
    return function (m) { return compare(m[spec[2]], expr.cmp, expr.values); };
  }

  /* A test of a motion for a parse tree; AND and OR test their operands in a loop (repeated
   * tags and facets once), so the call depth follows the nesting, not the number of terms. */
  function matcher(expr, tree, index) {
    switch (expr.op) {
      case "or":
      case "and": {
        var seen = {}, tests = [];
        expr.args.forEach(function (arg) {
          var key = arg.op === "tag" ? "t" + arg.node : arg.op === "facet" ? "f" + facetKey(arg) : null;
          if (key !== null && seen[key]) return;
          if (key !== null) seen[key] = true;
          tests.push(matcher(arg, tree, index));
        });
        var any = expr.op === "or";
        return function (m) {
          for (var k = 0; k < tests.length; k++) if (tests[k](m) === any) return any;
          return !any;
        };
      }
      case "not": { var e = matcher(expr.a, tree, index); return function (m) { return !e(m); }; }
      case "tag": {
        var below = tree.below(expr.node);
        return function (m) { return m.t.some(function (t) { return below[t]; }); };
      }
      default: return facetMatcher(expr, index);
    }
  }

  /* Ids of the index's motions that match the query, sorted; throws QueryError. */
  function run(text, index) {
    var tree = index.tree || (index.tree = new TreeIndex(index.nodes));
    var test = matcher(parse(text, tree), tree, index);
    return index.motions.filter(test).map(function (m) { return m.id; }).sort();
  }

  window.MotionQuery = { run: run, parse: parse, TreeIndex: TreeIndex, QueryError: QueryError };
})();
