// Offline use: every file of the page is cached on the first visit and served from the cache
// afterwards (cache first, then the network). build.sh writes the build's hash into CACHE, so
// a new build replaces the old files.
"use strict";

const CACHE = "wmr-playground-__BUILD__";
const FILES = ["./", "index.html", "style.css", "app.js", "worker.js", "wmr_web.wasm"];

self.addEventListener("install", (e) => {
  e.waitUntil(caches.open(CACHE).then((c) => c.addAll(FILES)).then(() => self.skipWaiting()));
});

self.addEventListener("activate", (e) => {
  e.waitUntil(
    caches.keys().then((keys) => Promise.all(keys.filter((k) => k !== CACHE).map((k) => caches.delete(k)))).then(() => self.clients.claim())
  );
});

self.addEventListener("fetch", (e) => {
  const url = new URL(e.request.url);
  if (e.request.method !== "GET" || url.origin !== location.origin) return;
  e.respondWith(caches.match(e.request, { ignoreSearch: true }).then((hit) => hit || fetch(e.request)));
});
