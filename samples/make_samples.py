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
