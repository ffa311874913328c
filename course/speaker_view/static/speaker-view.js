// The course's decks in reveal.js's speaker view (jupyterlab-rise 0.43.1), see docs/presenting.md.
//
// The view copies each notes cell's HTML into a page of its own that has none of JupyterLab's
// or MathJax's style sheets: the cell's hidden Markdown source shows above the rendered text,
// and the math of the rendered text shows as nothing. When the deck opens the view, this gives
// it the deck's MathJax style sheet and hides the source; in the view's two slide previews (the
// deck again, loaded "?receiver") it hides RISE's help button, which belongs to the deck.
//
// A JupyterLab extension written by hand, with nothing to build: JupyterLab and the RISE
// slideshow load every installed one (module federation) by calling init, then get.
(function () {
  "use strict";
  const VIEW = "reveal.js - Notes";              // the window name reveal.js's notes plugin opens
  const NOTES = ".speaker-controls-notes .value";
  const HIDDEN = NOTES + " .lm-mod-hidden, " + NOTES + " .jp-InputPrompt, "
               + NOTES + " .jp-Collapser { display: none !important; }\n"
               + NOTES + " .jp-RenderedMarkdown p:first-child { margin-top: 0; }";

  function style(doc, id, text) {
    let sheet = doc.getElementById(id);
    if (!sheet) {
      sheet = doc.createElement("style");
      sheet.id = id;
      doc.head.appendChild(sheet);
    }
    if (sheet.textContent !== text) sheet.textContent = text;
  }

  function mathStyles() {         // MathJax 3 inserts a rule for each glyph it meets, by CSSOM
    return [...document.querySelectorAll("style[id^='MJX-']")]
      .flatMap(s => [...s.sheet.cssRules].map(rule => rule.cssText)).join("\n");
  }

  function dress(view) {
    if (!view.document.head) return false;
    style(view.document, "quatlib-notes", HIDDEN);
    style(view.document, "quatlib-mathjax", mathStyles());
    new view.MutationObserver(() => style(view.document, "quatlib-mathjax", mathStyles()))
      .observe(view.document.body, {childList: true, subtree: true});
    return true;
  }

  function activate() {
    if (/(\?|&)receiver/.test(window.location.search)) {
      style(document, "quatlib-receiver", "#help-b { display: none !important; }");
      return;
    }
    const open = window.open;
    window.open = function (url, name, features) {
      const view = open.call(window, url, name, features);
      if (view && name === VIEW) {                // the plugin writes the page right after this
        const wait = () => dress(view) || setTimeout(wait, 10);
        setTimeout(wait, 0);
      }
      return view;
    };
  }

  const plugin = {id: "quatlib-speaker-view:plugin", autoStart: true, activate};
  const scope = (window._JUPYTERLAB = window._JUPYTERLAB || {});
  scope["quatlib-speaker-view"] = {
    init: () => Promise.resolve(),
    get: () => Promise.resolve(() => ({__esModule: true, default: plugin})),
  };
})();
