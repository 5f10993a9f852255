// MARS viewer on a base map (MapLibre GL, shipped in vendor/, no CDN). Loaded as a module by index.html.
// With `mars serve --basemap FILE|URL`, the viewer's drawing of the grid (heatmap, hatched no-go and outside
// cells, path, pin, drones, person) is laid on the map as an image whose corners are the grid's corners, with
// the area outline and the no-go zones as lines, a scale bar, a north arrow and the cursor's lat/lon.
// Without a base map nothing changes: the plain-background canvas stays.
import * as maplibregl from "./vendor/maplibre-gl/maplibre-gl.mjs";

const api = "/api/v1";
const $ = (id) => document.getElementById(id);

async function json(path, headers) {
  const r = await fetch(api + path, { headers: headers || {} });
  if (!r.ok) throw new Error(path + ": " + r.status);
  return r.json();
}

function baseSource(cfg) {
  if (cfg.kind === "pmtiles") {
    return { type: "raster", url: "pmtiles://" + location.origin + cfg.url, tileSize: 256 };
  }
  const url = cfg.url.startsWith("/") ? location.origin + cfg.url : cfg.url;
  return { type: "raster", tiles: [url], tileSize: 256, minzoom: cfg.minzoom, maxzoom: cfg.maxzoom,
    attribution: cfg.attribution || "" };
}

async function start() {
  const view = window.marsViewer;
  const r = await fetch(api + "/basemap");
  if (!r.ok || !view) return; // a server without the base-map routes: the plain canvas stays
  const cfg = await r.json();
  if (cfg.kind === "none") return;
  if (cfg.kind === "pmtiles") {
    await new Promise((ok, fail) => { // a classic script: it defines the global `pmtiles`
      const el = document.createElement("script");
      el.src = "vendor/pmtiles/pmtiles.js"; el.onload = ok; el.onerror = () => fail(new Error("pmtiles.js"));
      document.head.appendChild(el);
    });
    maplibregl.addProtocol("pmtiles", new window.pmtiles.Protocol().tile);
  }
  const token = new URLSearchParams(location.search).get("token") || localStorage.getItem("mars-token") || "";
  const auth = token ? { Authorization: "Bearer " + token } : {};
  while (!view.missionId || !view.snapshot) await new Promise((ok) => setTimeout(ok, 100));
  const area = await json("/missions/" + encodeURIComponent(view.missionId) + "/area", auth);
  const corners = area.corners.map((c) => [c.lon_deg, c.lat_deg]); // NW, NE, SE, SW at heading 0
  document.body.classList.add("on-map");
  view.mapMode = true;
  view.render();
  const canvas = $("grid");
  const map = new maplibregl.Map({
    container: "map", attributionControl: { compact: true }, fadeDuration: 0, dragRotate: true,
    style: {
      version: 8,
      sources: { base: baseSource(cfg) },
      layers: [
        { id: "background", type: "background", paint: { "background-color": "#15121c" } },
        { id: "base", type: "raster", source: "base" },
      ],
    },
    bounds: lonLatBounds(corners), fitBoundsOptions: { padding: 48, animate: false },
  });
  window.marsMap = map; // for tests and for the curious
  map.addControl(new maplibregl.NavigationControl({ showCompass: true, visualizePitch: false }), "top-right");
  map.addControl(new maplibregl.ScaleControl({ maxWidth: 140, unit: "metric" }), "bottom-left");
  map.on("rotate", () => { $("north").style.transform = "rotate(" + (-map.getBearing()) + "deg)"; });
  map.on("mousemove", (ev) => {
    $("cursor").textContent = ev.lngLat.lat.toFixed(6) + ", " + ev.lngLat.lng.toFixed(6);
  });
  map.on("load", () => {
    map.addSource("grid", { type: "image", url: canvas.toDataURL("image/png"), coordinates: corners });
    map.addLayer({ id: "grid", type: "raster", source: "grid",
      paint: { "raster-opacity": 0.9, "raster-fade-duration": 0, "raster-resampling": "nearest" } });
    const lines = { type: "FeatureCollection", features: [] };
    if (area.area) lines.features.push({ type: "Feature", properties: { kind: "area" }, geometry: area.area });
    for (const z of area.no_go) {
      lines.features.push({ type: "Feature", properties: { kind: "no_go" },
        geometry: { type: z.type, coordinates: z.coordinates } });
    }
    map.addSource("outlines", { type: "geojson", data: lines });
    map.addLayer({ id: "outlines", type: "line", source: "outlines",
      paint: { "line-color": ["match", ["get", "kind"], "area", "#fde725", "#ff3b3b"], "line-width": 2 } });
    view.onRender = () => {
      const src = map.getSource("grid");
      if (src) src.updateImage({ url: canvas.toDataURL("image/png"), coordinates: corners });
    };
    view.onRender();
    document.body.dataset.map = "ready";
  });
}

function lonLatBounds(corners) {
  const lons = corners.map((c) => c[0]), lats = corners.map((c) => c[1]);
  return [[Math.min(...lons), Math.min(...lats)], [Math.max(...lons), Math.max(...lats)]];
}

start().catch((err) => { const e = $("error"); if (e) e.textContent = "base map: " + err.message; });
