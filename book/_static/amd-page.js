// The book's page script (registered in _config.yml, html_js_files, after require.js and before
// the widget manager embed-amd.js). Four jobs:
//
// 1. The widget manager's fonts: each module bundled in embed-amd.js ("@jupyter-widgets/base",
//    ".../html-manager", ".../html-manager/dist/libembed-amd", ...) resolves its font files against
//    the URI require.js gives the module, which by default is next to the *page*. Map the module
//    paths to the folder the fonts were fetched into (_static/vendor/html-manager, by
//    scripts/fetch_widget_js.sh); the modules themselves are all defined inside embed-amd.js.
// 2. The widget manager typesets widget labels with MathJax 2's MathJax.Hub.Queue; the book runs
//    MathJax 3. Give MathJax 3 a Hub whose Queue forwards to typesetPromise.
// 3. MathJax 3 cannot break a display equation into lines: scale one that is wider than the
//    content column down until it fits (again when the window is resized).
// 4. Code and tables that wrap readably (book/_static/amd.css wraps them): each line of a code
//    cell becomes a block with a hanging indent, so a wrapped line's continuation is indented
//    past the line's own indentation; table headers may break after an underscore.
(function () {
  "use strict";
  var script = document.currentScript;
  var here = script && script.src ? script.src : document.baseURI;

  // 1. Widget fonts next to embed-amd.js.
  if (window.require && typeof window.require.config === "function") {
    var fonts = new URL("vendor/html-manager", here).href;
    window.require.config({
      paths: {"@jupyter-widgets": fonts, "@jupyter-widgets/html-manager/dist": fonts}
    });
  }

  // 2. MathJax.Hub.Queue(["Typeset", MathJax.Hub, element], ...) for MathJax 3.
  function typeset(elements) {
    var mj = window.MathJax;
    if (!mj || typeof mj.typesetPromise !== "function") { return Promise.resolve(); }
    var ready = mj.startup && mj.startup.promise ? mj.startup.promise : Promise.resolve();
    return ready.then(function () { return mj.typesetPromise(elements); })
                .then(function () { fitEquations(elements ? elements : [document]); })
                .catch(function (err) { console.warn("amd-page.js: typesetting failed", err); });
  }
  var hub = {
    Queue: function () {
      var chain = Promise.resolve();
      Array.prototype.forEach.call(arguments, function (job) {
        chain = chain.then(function () {
          if (typeof job === "function") { return job(); }
          if (Array.isArray(job) && job[0] === "Typeset") {
            return typeset(job[2] ? [job[2]] : undefined);
          }
          return undefined;
        });
      });
      return chain;
    },
    Typeset: function (element) { return typeset(element ? [element] : undefined); }
  };

  // 3. Display equations scaled to the column.
  function fitEquations(roots) {
    (roots || [document]).forEach(function (root) {
      if (!root || !root.querySelectorAll) { return; }
      root.querySelectorAll('mjx-container[display="true"]').forEach(fitOne);
    });
  }
  function fitOne(container) {
    if (container.dataset.amdFontSize === undefined) {
      container.dataset.amdFontSize = container.style.fontSize || "";
    }
    container.style.fontSize = container.dataset.amdFontSize;  // the size MathJax chose
    var math = container.querySelector("mjx-math");
    var box = container.parentElement;
    if (!math || !box) { return; }
    var available = box.clientWidth - 8;
    var needed = math.getBoundingClientRect().width;
    if (needed <= available || available <= 0) { return; }
    var size = parseFloat(getComputedStyle(container).fontSize);
    container.style.fontSize = (size * available / needed).toFixed(2) + "px";
  }
  var resizeTimer = null;
  window.addEventListener("resize", function () {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(function () { fitEquations([document]); }, 150);
  });

  // MathJax 3 replaces window.MathJax (its configuration until then) when it starts; hook its
  // startup so that the Hub shim and the fitting are in place once it has typeset the page.
  var mj = window.MathJax;
  if (mj && mj.version) {                       // already started
    mj.Hub = mj.Hub || hub;
    if (mj.startup && mj.startup.promise) { mj.startup.promise.then(function () { fitEquations(); }); }
  } else if (mj) {                              // the configuration object: MathJax comes later
    var startup = mj.startup = mj.startup || {};
    var ready = startup.ready;
    var pageReady = startup.pageReady;
    startup.ready = function () {
      if (ready) { ready(); } else { window.MathJax.startup.defaultReady(); }
      window.MathJax.Hub = window.MathJax.Hub || hub;
    };
    startup.pageReady = function () {
      var done = pageReady ? pageReady() : window.MathJax.startup.defaultPageReady();
      return Promise.resolve(done).then(function () { fitEquations(); });
    };
  }
  // A page without MathJax: the widget manager sees no window.MathJax and skips typesetting.

  // 4. Code lines with hanging indents; breakable table headers.
  var HANG = 4;  // characters a wrapped continuation is indented by
  function codeLines(pre) {
    var lines = [[]];
    Array.prototype.forEach.call(pre.childNodes, function (node) {
      var text = node.textContent;
      if (text.indexOf("\n") < 0) { lines[lines.length - 1].push(node.cloneNode(true)); return; }
      text.split("\n").forEach(function (part, i) {
        if (i > 0) { lines.push([]); }
        if (!part) { return; }
        if (node.nodeType === Node.TEXT_NODE) {
          lines[lines.length - 1].push(document.createTextNode(part));
        } else {  // a token spanning lines (a long string): one copy of it per line
          var copy = document.createElement(node.tagName);
          copy.className = node.className;
          copy.textContent = part;
          lines[lines.length - 1].push(copy);
        }
      });
    });
    if (lines.length > 1 && lines[lines.length - 1].length === 0) { lines.pop(); }
    return lines;
  }
  function hangCode(root) {
    root.querySelectorAll(".bd-article div.highlight pre").forEach(function (pre) {
      if (pre.dataset.amdLines) { return; }
      var lines = codeLines(pre);
      var frag = document.createDocumentFragment();
      lines.forEach(function (nodes, i) {
        var line = document.createElement("span");
        line.className = "amd-code-line";
        nodes.forEach(function (n) { line.appendChild(n); });
        var indent = /^ */.exec(line.textContent)[0].length;
        line.style.paddingLeft = (indent + HANG) + "ch";
        line.style.textIndent = "-" + (indent + HANG) + "ch";
        // The newline inside the block: a copy (sphinx-copybutton reads a detached clone's text)
        // keeps the lines, and a block's trailing newline draws no extra line.
        if (i < lines.length - 1) { line.appendChild(document.createTextNode("\n")); }
        frag.appendChild(line);
      });
      pre.textContent = "";
      pre.appendChild(frag);
      pre.dataset.amdLines = String(lines.length);
    });
  }
  function breakableHeaders(root) {
    root.querySelectorAll(".bd-article table.dataframe thead th").forEach(function (th) {
      var walker = document.createTreeWalker(th, NodeFilter.SHOW_TEXT);
      var texts = [];
      while (walker.nextNode()) { texts.push(walker.currentNode); }
      texts.forEach(function (t) {
        if (t.data.indexOf("_") < 0) { return; }
        var frag = document.createDocumentFragment();
        t.data.split("_").forEach(function (part, i, all) {
          frag.appendChild(document.createTextNode(part + (i < all.length - 1 ? "_" : "")));
          if (i < all.length - 1) { frag.appendChild(document.createElement("wbr")); }
        });
        t.parentNode.replaceChild(frag, t);
      });
    });
  }
  function tidy() { hangCode(document); breakableHeaders(document); }
  if (document.readyState === "loading") { document.addEventListener("DOMContentLoaded", tidy); }
  else { tidy(); }
})();
