import { defineConfig } from "vite";

// Built into server/web_dist (package data of the server, so the wheel carries it), which
// the FastAPI app serves at "/".
export default defineConfig({
  base: "./",
  build: {
    outDir: "../server/web_dist",
    emptyOutDir: true,
    chunkSizeWarningLimit: 1000,
    // The console, and the phone-as-IMU page (/phone, server/phone.py).
    rollupOptions: { input: { main: "index.html", phone: "phone.html" } },
  },
  server: {
    proxy: {
      "/api": "http://127.0.0.1:8000",
      "/ws": { target: "ws://127.0.0.1:8000", ws: true },
    },
  },
});
