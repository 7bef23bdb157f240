/* cra view: the stepper of a counting reward automaton's page (cra_lang/view).
 *
 * Steps the compiled machine's tables exactly as cra_lang.machine.Machine.step does:
 * cell = (state * |labels| + label) * 2^k + Z(c), Z(c) bit i set when counter i is non-zero;
 * the next state, the counter increments, the reward id and the rule that fired are read at
 * that cell.  Trace tokens are read as cra_lang.machine.trace.parse_trace reads them.  Nothing
 * from the spec is evaluated or written as HTML: text goes in through textContent only.
 */
(function () {
  "use strict";

  // The digits JavaScript prints for a number; cra_lang.view.page.js_number prints the same.
  function num(x) { return String(x); }

  function el(tag, cls, text) {
    var e = document.createElement(tag);
    if (cls) { e.className = cls; }
    if (text !== undefined) { e.textContent = text; }
    return e;
  }

  function parseToken(d, tok, pos) {
    var where = "trace token " + pos + " '" + tok + "': ";
    if (tok === "-") { return 0; }
    var parts = tok.split("+"), seen = {}, ids = [], i;
    for (i = 0; i < parts.length; i++) {
      if (parts[i] && Object.prototype.hasOwnProperty.call(seen, parts[i])) {
        throw new Error(where + "proposition '" + parts[i] + "' is named twice");
      }
      seen[parts[i]] = true;
    }
    for (i = 0; i < parts.length; i++) {
      if (!parts[i]) { throw new Error(where + "malformed label token '" + tok + "'"); }
    }
    for (i = 0; i < parts.length; i++) {
      var at = d.propositions.indexOf(parts[i]);
      if (at < 0) {
        throw new Error(where + "unknown proposition '" + parts[i] + "'; known: " +
                        (d.propositions.join(", ") || "(none)"));
      }
      if (ids.indexOf(at) < 0) { ids.push(at); }
    }
    ids.sort(function (a, b) { return a - b; });
    if (d.exclusive) {
      if (ids.length > 1) {
        throw new Error(where + "propositions are exclusive, but " +
                        ids.map(function (j) { return d.propositions[j]; }).join(", ") +
                        " hold together");
      }
      return ids.length ? ids[0] + 1 : 0;
    }
    var mask = 0;
    for (i = 0; i < ids.length; i++) { mask += Math.pow(2, ids[i]); }
    return mask;
  }

  function parseTrace(d, text) {
    var toks = text.split(/\s+/).filter(function (t) { return t.length > 0; });
    return toks.map(function (t, i) { return parseToken(d, t, i + 1); });
  }

  function init(root) {
    root.setAttribute("data-cra-ready", "1");
    var d = JSON.parse(root.querySelector("script.cra-data").textContent);
    var nL = d.shape[1], nZ = d.shape[2], k = d.counters.length;
    var svg = root.querySelector("svg.cra-drawing");
    var q = function (sel) { return root.querySelector(sel); };
    var labels = [], run = null;

    function replay() {
      var u = d.start, c = d.initial.slice(), total = 0, terms = [], steps = [], left = 0;
      for (var n = 0; n < labels.length; n++) {
        if (d.kinds[u] !== "normal") { left = labels.length - n; break; }
        var z = 0;
        for (var i = 0; i < k; i++) { if (c[i] !== 0) { z += Math.pow(2, i); } }
        var cell = (u * nL + labels[n]) * nZ + z;
        var nc = c.slice();
        for (i = 0; i < k; i++) { nc[i] = c[i] + d.delta[cell * k + i]; }
        var rw = d.rewards[d.reward[cell]];
        if (rw.value !== null) {
          total += rw.value;
        } else {
          var t = terms.filter(function (x) { return x.text === rw.text; })[0];
          if (t) { t.count += 1; } else { terms.push({text: rw.text, count: 1}); }
        }
        u = d.next[cell];
        c = nc;
        steps.push({label: labels[n], state: u, counters: c, reward: rw, rule: d.rule[cell]});
      }
      labels = labels.slice(0, steps.length);
      return {state: u, counters: c, total: total, terms: terms, steps: steps, left: left};
    }

    function totalText(r) {
      var s = num(r.total);
      r.terms.forEach(function (t) { s += " + " + t.count + " × [" + t.text + "]"; });
      return s;
    }

    function verdict(r) {
      var kind = d.kinds[r.state];
      if (kind === "accept") { return "done: accepting terminal (success)"; }
      if (kind === "reject") { return "done: rejecting terminal (fail)"; }
      if (!d.continuing) { return "running"; }
      if (r.terms.length) { return "running (continuing task: success depends on the feature terms)"; }
      var bar = d.success_return === null ? "> 0" : ">= " + num(d.success_return);
      var ok = d.success_return === null ? r.total > 1e-9 : r.total >= d.success_return - 1e-9;
      return "running (continuing task, success when the return " + bar + ": " +
             (ok ? "success" : "no success yet") + ")";
    }

    function countersText(cs) {
      if (!k) { return "none"; }
      return d.counters.map(function (name, i) { return name + "=" + cs[i]; }).join(", ");
    }

    function mark(sel, cls, on) {
      root.querySelectorAll(sel).forEach(function (e) { e.classList.toggle(cls, on); });
    }

    function render(r, message) {
      q(".cra-step-n").textContent = String(r.steps.length);
      q(".cra-cur-state").textContent = d.states[r.state];
      var kind = d.kinds[r.state];
      q(".cra-cur-kind").textContent = kind === "accept" ? " (accepting)" :
        kind === "reject" ? " (rejecting)" : "";
      q(".cra-cur-counters").textContent = countersText(r.counters);
      q(".cra-total").textContent = totalText(r);
      q(".cra-verdict").textContent = verdict(r);
      q(".cra-verdict").setAttribute("data-kind", kind);
      q(".cra-message").textContent = message || "";
      if (svg) {
        mark(".cra-current", "cra-current", false);
        mark(".cra-taken", "cra-taken", false);
        mark('.cra-state[data-state="' + r.state + '"]', "cra-current", true);
        var last = r.steps[r.steps.length - 1];
        if (last && last.rule >= 0) {
          var edge = d.rules[last.rule].edge;
          mark('[data-edge="' + edge + '"]', "cra-taken", true);
          mark('.cra-rule[data-rule="' + last.rule + '"]', "cra-taken", true);
        }
      }
      var body = q(".cra-history tbody");
      while (body.firstChild) { body.removeChild(body.firstChild); }
      var rows = [{label: "", state: d.start, counters: d.initial, reward: null}].concat(r.steps);
      rows.forEach(function (s, i) {
        var tr = el("tr");
        tr.appendChild(el("td", "", String(i)));
        tr.appendChild(el("td", "", i ? d.labels[s.label] : ""));
        tr.appendChild(el("td", "", d.states[s.state]));
        tr.appendChild(el("td", "", countersText(s.counters)));
        tr.appendChild(el("td", "", !i ? "" : s.reward.value === null ? s.reward.text :
                          num(s.reward.value)));
        body.appendChild(tr);
      });
      var terminal = d.kinds[r.state] !== "normal";
      root.querySelectorAll(".cra-props button").forEach(function (b) { b.disabled = terminal; });
      q(".cra-back").disabled = r.steps.length === 0;
      q(".cra-trace").value = r.steps.map(function (s) { return d.labels[s.label]; }).join(" ");
    }

    function update(message) {
      run = replay();
      var note = run.left ? "a terminal state was reached at step " + run.steps.length + "; " +
        run.left + " remaining token(s) ignored" : "";
      render(run, message || note);
    }

    function push(label) {
      if (d.kinds[run.state] !== "normal") {
        render(run, "the episode is over (a terminal state); back or reset to go on");
        return;
      }
      labels.push(label);
      update();
    }

    // controls: a button per label (exclusive propositions) or toggles and a step button
    var props = q(".cra-props");
    function button(text, token, title) {
      var b = el("button", "cra-button", text);
      b.type = "button";
      if (token !== null) { b.setAttribute("data-token", token); }
      if (title) { b.title = title; }
      props.appendChild(b);
      return b;
    }
    if (d.exclusive) {
      d.labels.forEach(function (tok, i) {
        button(tok === "-" ? "∅ (-)" : tok, tok,
               tok === "-" ? "a step in which no proposition holds" : "a step in which " + tok +
               " holds").addEventListener("click", function () { push(i); });
      });
    } else {
      var on = d.propositions.map(function () { return false; });
      var stepButton = null;
      var token = function () {
        var ps = d.propositions.filter(function (p, i) { return on[i]; });
        return ps.length ? ps.join("+") : "-";
      };
      d.propositions.forEach(function (p, i) {
        var b = button(p, null, "toggle " + p);
        b.setAttribute("data-prop", p);
        b.setAttribute("aria-pressed", "false");
        b.addEventListener("click", function () {
          on[i] = !on[i];
          b.setAttribute("aria-pressed", on[i] ? "true" : "false");
          stepButton.textContent = "step " + token();
        });
      });
      stepButton = button("step -", null, "one step with the toggled propositions");
      stepButton.classList.add("cra-step");
      stepButton.addEventListener("click", function () {
        var mask = 0;
        on.forEach(function (v, i) { if (v) { mask += Math.pow(2, i); } });
        push(mask);
      });
    }
    q(".cra-back").addEventListener("click", function () { labels.pop(); update(); });
    q(".cra-reset").addEventListener("click", function () { labels = []; update(); });
    q(".cra-trace-form").addEventListener("submit", function (ev) {
      ev.preventDefault();
      try {
        labels = parseTrace(d, q(".cra-trace").value);
      } catch (err) {
        q(".cra-message").textContent = "error: " + err.message;
        return;
      }
      update();
    });
    labels = d.trace.slice();
    update();
  }

  document.querySelectorAll("[data-cra-view]:not([data-cra-ready])").forEach(init);
})();
