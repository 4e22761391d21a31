// The simulator's thread: loads wmr_web.wasm (crates/wmr-web, built by build.sh) and answers
// the page's requests one at a time. A request is the JSON object of wmr_web::handle; the reply
// is its JSON text, with the wall time of the call in milliseconds. The page never waits on
// this thread: a run of a few hundred milliseconds leaves the controls responsive.
"use strict";

let wasm = null;

const loaded = (async () => {
  const response = await fetch("wmr_web.wasm");
  if (!response.ok) throw new Error(`wmr_web.wasm: HTTP ${response.status}`);
  const bytes = await response.arrayBuffer();
  const { instance } = await WebAssembly.instantiate(bytes, {});
  wasm = instance.exports;
})();

const encoder = new TextEncoder();
const decoder = new TextDecoder();

// wmr_web::abi's protocol: the request into wasm memory, handle, the reply out of it.
function handle(request) {
  const bytes = encoder.encode(JSON.stringify(request));
  const at = wasm.wmr_alloc(bytes.length);
  new Uint8Array(wasm.memory.buffer, at, bytes.length).set(bytes);
  wasm.wmr_handle(at, bytes.length);
  return decoder.decode(new Uint8Array(wasm.memory.buffer, wasm.wmr_reply_ptr(), wasm.wmr_reply_len()));
}

self.onmessage = async (event) => {
  const { id, request } = event.data;
  try {
    await loaded;
    const t0 = performance.now();
    const text = handle(request);
    postMessage({ id, text, ms: performance.now() - t0 });
  } catch (e) {
    // A trap (a panic aborts in the wasm build) leaves the module unusable: the page starts a
    // fresh worker after this message.
    postMessage({ id, failed: String(e && e.message ? e.message : e) });
  }
};
