// MathJax 3 for the pages' TeX (pymdownx.arithmatex, generic mode). The script itself is served
// from the site (docs/hooks.py copies it from the django-static-mathjax package): no network.
window.MathJax = {
  tex: {
    inlineMath: [["\\(", "\\)"]],
    displayMath: [["\\[", "\\]"]],
    processEscapes: true,
    processEnvironments: true,
    tags: "none",
  },
  svg: { fontCache: "global" },
  options: {
    ignoreHtmlClass: ".*|",
    processHtmlClass: "arithmatex",
  },
};
