() => {
  for (const s of document.querySelectorAll('script')) s.remove();
  for (const id of ['MathJax_Message', 'MathJax_Hidden', 'MathJax_SVG_Hidden', 'MathJax_Font_Test'])
    { const e = document.getElementById(id); if (e) e.remove(); }
  for (const e of document.querySelectorAll('div[style*="visibility: hidden"]'))
    if (!e.closest('main')) e.remove();
  return '<!DOCTYPE html>\n' + document.documentElement.outerHTML + '\n';
}
