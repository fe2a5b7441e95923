// A small line plot on a 2D canvas: one curve per run (the selected one bold), the pair marked.
const PALETTE = ['#e6553c', '#4a8cf0', '#3cc060', '#d0a020', '#b060d0', '#40c0c0', '#909090'];

export function drawPlot(canvas, title, curves, markX) {
  const g = canvas.getContext('2d');
  const w = canvas.width, h = canvas.height, left = 42, right = 8, top = 16, bottom = 18;
  g.clearRect(0, 0, w, h);
  const all = curves.flatMap((c) => c.points);
  g.fillStyle = '#9ab';
  g.font = '11px sans-serif';
  g.fillText(title, left, 11);
  if (!all.length) return;
  const xMax = Math.max(1, ...all.map((p) => p[0]));
  const yMax = Math.max(1e-9, ...all.map((p) => p[1]));
  const x = (v) => left + (v / xMax) * (w - left - right);
  const y = (v) => h - bottom - (v / yMax) * (h - top - bottom);
  g.strokeStyle = '#444a52';
  g.beginPath();
  g.moveTo(left, top);
  g.lineTo(left, h - bottom);
  g.lineTo(w - right, h - bottom);
  g.stroke();
  g.fillText(yMax.toPrecision(2), 2, top + 4);
  g.fillText('0', 30, h - bottom);
  g.fillText(`${xMax} pairs`, w - right - 48, h - 4);
  curves.forEach((c, i) => {
    if (!c.points.length) return;
    g.strokeStyle = PALETTE[i % PALETTE.length];
    g.lineWidth = c.bold ? 2.2 : 0.8;
    g.globalAlpha = c.bold ? 1 : 0.6;
    g.beginPath();
    c.points.forEach(([px, py], j) => (j ? g.lineTo(x(px), y(py)) : g.moveTo(x(px), y(py))));
    g.stroke();
    if (c.bold) g.fillText(c.label, w - right - 90, top + 10);
  });
  g.globalAlpha = 1;
  g.lineWidth = 1;
  g.strokeStyle = '#ffe040';
  g.beginPath();
  g.moveTo(x(markX), top);
  g.lineTo(x(markX), h - bottom);
  g.stroke();
}
