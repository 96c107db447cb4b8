"""Make the bundled samples: CC0 crops of scikit-image photos, and a colour texture drawn here."""
import cv2, numpy as np, skimage.data as d
def save(name, rgb):
    cv2.imwrite(f"samples/{name}.png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR) if rgb.ndim == 3 else rgb)
# brick: downscale 2x so a 96 px crop holds several bricks
b = cv2.resize(d.brick(), (256, 256), interpolation=cv2.INTER_AREA)
save("brick", b[40:136, 40:136])
g = cv2.resize(d.gravel(), (256, 256), interpolation=cv2.INTER_AREA)
save("gravel", g[60:156, 60:156])
gr = d.grass()[100:196, 100:196]
save("grass", gr)
# pebbles: coloured random discs with shading, drawn with OpenCV (made for this project, CC0)
rng = np.random.default_rng(7)
n = 96
img = np.zeros((n, n, 3), np.float32) + np.array([0.35, 0.30, 0.25], np.float32)
yy, xx = np.mgrid[0:n, 0:n]
for _ in range(70):
    cy, cx, r = rng.uniform(0, n), rng.uniform(0, n), rng.uniform(4, 9)
    col = np.array([rng.uniform(0.5, 0.95), rng.uniform(0.3, 0.7), rng.uniform(0.1, 0.4)], np.float32)
    # toroidal distance so the sample itself tiles
    dy = np.minimum(abs(yy - cy), n - abs(yy - cy)); dx = np.minimum(abs(xx - cx), n - abs(xx - cx))
    dd = np.sqrt(dy**2 + dx**2) / r
    m = dd < 1
    shade = np.sqrt(np.clip(1 - dd**2, 0, 1))[..., None]
    img[m] = (col * (0.45 + 0.55 * shade))[m]
img += rng.normal(0, 0.02, img.shape).astype(np.float32)
save("pebbles", (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8))
# material/: "cobbles", a colour + 16-bit height material set aligned pixel for pixel (made for this
# project, CC0): Voronoi stones on a torus (so it tiles), domed by the distance to the cell border.
import os
from scipy.ndimage import gaussian_filter
os.makedirs("samples/material", exist_ok=True)
rng = np.random.default_rng(11)
n, k = 128, 36
pts = rng.uniform(0, n, (k, 2))
yy, xx = np.mgrid[0:n, 0:n].astype(np.float64)
d = np.full((k, n, n), np.inf)
for i, (py, px) in enumerate(pts):
    for oy in (-n, 0, n):
        for ox in (-n, 0, n):
            d[i] = np.minimum(d[i], np.hypot(yy - py - oy, xx - px - ox))
order = np.sort(d, axis=0)
cell = np.argmin(d, axis=0)
edge = (order[1] - order[0]) / 2  # distance to the cell border
dome = np.sqrt(np.clip(edge / 6.0, 0, 1))  # rounded stones, flat mortar between them
grain = gaussian_filter(rng.normal(0, 1, (n, n)), 1.0, mode="wrap")
grain /= grain.std()
height = np.clip(0.1 + 0.8 * dome * rng.uniform(0.75, 1.0, k)[cell] + 0.03 * grain, 0, 1)
base = rng.uniform(0.35, 0.65, (k, 1)) * np.array([1.0, 0.92, 0.82]) + rng.uniform(-0.025, 0.025, (k, 3))
stone = base[cell] * (0.7 + 0.3 * dome[..., None]) + 0.03 * grain[..., None]
mortar = np.array([0.22, 0.2, 0.18]) + 0.02 * grain[..., None]
w = np.clip(edge / 1.5, 0, 1)[..., None]
colour = np.clip(w * stone + (1 - w) * mortar, 0, 1)
cv2.imwrite("samples/material/color.png", cv2.cvtColor((colour * 255 + 0.5).astype(np.uint8), cv2.COLOR_RGB2BGR))
cv2.imwrite("samples/material/height.png", (height * 65535 + 0.5).astype(np.uint16))
# The matching tangent-space normal map (OpenGL green), baked from the height with the renderer's own
# differences; scale and extent as on the demo's sphere (one copy spans about pi x pi world units).
import sys
sys.path.insert(0, ".")
from render.normal_map import from_height  # noqa: E402
height16 = (height * 65535 + 0.5).astype(np.uint16)  # the height file's own values
normal = from_height(height16.astype(np.float32) / 65535, scale=0.06, extent=(np.pi, np.pi))
cv2.imwrite("samples/material/normal.png", cv2.cvtColor((normal * 255 + 0.5).astype(np.uint8), cv2.COLOR_RGB2BGR))
