// Renders a replay HTML in node with a minimal stub of the DOM (no browser needed): runs the
// page's inline script, draws frame FRAME (default: the page's own start frame) and writes each
// view's pixels as raw RGBA (W x H x 4 bytes) to OUT<k>.rgba; prints one JSON line per view.
// Usage: node render_replay.js PAGE.html OUT [FRAME]
"use strict";
const fs = require("fs");
const [, , htmlPath, outPrefix, frameArg] = process.argv;
const html = fs.readFileSync(htmlPath, "utf8");
const data = html.match(/<script id="replay-data" type="application\/json">([\s\S]*?)<\/script>/)[1];
const code = html.match(/<script>\n"use strict";([\s\S]*?)<\/script>/)[1];
const canvases = [];
function element(tag) {
  const e = {
    tag, children: [], style: {}, dataset: {}, textContent: "", className: "", innerHTML: "",
    appendChild(c) { this.children.push(c); return c; },
    addEventListener() {}, insertAdjacentHTML() {},
  };
  if (tag === "canvas") {
    e.getContext = () => {
      const ctx = {
        img: null, texts: [], markers: [], fillStyle: "", font: "", lineWidth: 1, strokeStyle: "",
        createImageData(w, h) { return { width: w, height: h, data: new Uint8ClampedArray(w * h * 4) }; },
        putImageData(img) { this.img = img; },
        fillRect() {}, clearRect() {}, fillText(t) { this.texts.push(t); },
        beginPath() {}, arc(x, y, r) { this.circle = [x, y, r]; },
        fill() { if (this.circle) this.markers.push(this.circle); this.circle = null; },
        stroke() {},
      };
      e.ctx = ctx;
      return ctx;
    };
    canvases.push(e);
  }
  return e;
}
const ids = {};
global.document = {
  getElementById(id) { return id === "replay-data" ? { textContent: data } : (ids[id] ||= element("div")); },
  createElement: element,
  querySelector() { return element("span"); },
  querySelectorAll() { return []; },
  title: "",
};
global.window = { addEventListener() {} };
global.performance = { now: () => 0 };
global.requestAnimationFrame = () => {};
let src = code;
if (frameArg !== undefined) src = src.replace(/\ndraw\(\);\s*$/, `\nframe=${+frameArg};\ndraw();`);
eval(src);
let k = 0;
for (const c of canvases) {
  if (!c.ctx || !c.ctx.img || c.ctx.img.height < 100) continue;  // the timeline bars
  const out = `${outPrefix}${k}.rgba`;
  fs.writeFileSync(out, Buffer.from(c.ctx.img.data.buffer));
  console.log(JSON.stringify({ file: out, width: c.ctx.img.width, height: c.ctx.img.height,
    texts: c.ctx.texts, markers: c.ctx.markers }));
  k++;
}
