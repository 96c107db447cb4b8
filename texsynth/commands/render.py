"""``texsynth render``: a texture on a plane, a cylinder or a sphere, ray cast and shaded."""
from __future__ import annotations

import argparse

from ..clitools import UsageError, add_common, check_output_arg, parse_wh, read_image_arg, write_image_arg

SHAPE_VIEWS = "sphere: azimuth -60, elevation 20, distance 3.6, fov 38; " \
              "cylinder: -60, 25, 3.9, 38; plane: -90, 50, 2.2, 45"


def _floats(text: str, n: int | None, option: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(x) for x in str(text).replace(" ", "").split(","))
    except ValueError:
        vals = ()
    if not vals or (n is not None and len(vals) != n):
        want = f"{n} comma-separated numbers" if n else "comma-separated numbers"
        raise UsageError(f"{option} must be {want}, got {text!r}")
    return vals


def _wang_texture(folder, n: int, seed: int):
    """A periodic n x n block of a saved tile set's hashed layout."""
    from mapping.wang import compose

    from .wang import load_set

    meta, tiles, _, _ = load_set(folder)
    T = int(meta["tile"])
    return compose(tiles, meta["kind"], int(meta["colors"]), (n * T, n * T), seed=seed, period=(n, n))


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "render",
        help="render a texture on a plane, cylinder or sphere (ray casting, Phong shading, bump or normal maps)",
        description=(
            "Ray cast one textured object with a pinhole camera, filter the texture with "
            "the chosen filter (footprint from ray differentials), shade it with the "
            "Phong / Blinn-Phong model (texture colour as Kd) and optionally bump map it "
            "(Blinn 1978) with the luminance of a height image, or shade it with a tangent-space "
            "normal map. World z is up; the camera orbits the object; the light is given in view "
            "space. Rendering draws no random numbers, so there is no --seed: the same command "
            "gives the same bytes. An RGBA (or gray + alpha) texture keeps its alpha, unshaded: "
            "alpha = texture alpha x coverage, 0 on the background."
        ),
    )
    p.add_argument("texture", metavar="TEXTURE", nargs="?", default=None,
                   help="texture image (gray or colour); or --wang DIR")
    p.add_argument("--wang", metavar="DIR", default=None,
                   help="texture the object with a tile set written by 'texsynth wang': a block of "
                        "--wang-tiles x --wang-tiles tiles of its hashed layout, wrapping at the block's "
                        "sides (so it repeats seamlessly), filtered like any texture, mipmaps across the "
                        "tile borders included (default: off)")
    p.add_argument("--wang-tiles", type=int, default=8, metavar="N",
                   help="with --wang: tiles along each side of the block, 1 to 64 (default: %(default)s)")
    p.add_argument("--layout-seed", type=int, default=0, metavar="N",
                   help="with --wang: seed of the tile layout (default: %(default)s)")
    add_common(p, seed=False)
    p.add_argument("--shape", choices=("plane", "cylinder", "sphere"), default="sphere",
                   help="object to render (default: %(default)s)")
    p.add_argument("--filter", choices=("nearest", "bilinear", "mipmap", "ripmap"), default="mipmap",
                   help="texture filter (default: %(default)s)")
    p.add_argument("--wrap", choices=("repeat", "clamp", "mirror"), default="repeat",
                   help="texture wrap mode outside [0, 1] (default: %(default)s)")
    p.add_argument("--size", default="512x512", metavar="WxH",
                   help="output size in pixels (default: %(default)s)")
    p.add_argument("--repeat", default=None, metavar="U,V",
                   help="texture repeats in u and v; whole numbers in u on the cylinder and sphere "
                        "(default: per shape, keeping texels square: sphere 2,1; cylinder 6,1; plane 1,1)")
    p.add_argument("--bump", default=None, metavar="HEIGHT.png",
                   help="height image for bump mapping, its luminance is the height "
                        "(default: none; may be the texture itself)")
    p.add_argument("--bump-scale", type=float, default=0.02, metavar="S",
                   help="bump height in world units per unit of luminance; the sphere has radius 1 "
                        "(default: %(default)s)")
    p.add_argument("--normal-map", default=None, metavar="NORMAL.png",
                   help="tangent-space normal map, RGB = (n + 1) / 2 (an alpha channel is ignored), sampled "
                        "at the texture's (u, v) with its filter and wrap, so its size need not match the "
                        "texture's; not together with --bump (default: none)")
    p.add_argument("--normal-convention", choices=("opengl", "directx"), default="opengl",
                   help="green channel of --normal-map: opengl = +Y up the image (Blender, most of the "
                        "Nexuiz maps), directx = +Y down (3ds Max, Unreal) (default: %(default)s)")
    p.add_argument("--light", default="-1,1,1", metavar="X,Y,Z",
                   help="direction towards the light in view space: x right, y up, z towards the viewer "
                        "(default: %(default)s, upper left)")
    p.add_argument("--light-intensity", type=float, default=1.0, metavar="IP",
                   help="light intensity Ip (default: %(default)s)")
    p.add_argument("--azimuth", type=float, default=None, metavar="DEG",
                   help="camera azimuth, counter-clockwise from +x seen from above; the seam u=0 is at 0 "
                        f"(default: per shape; {SHAPE_VIEWS})")
    p.add_argument("--elevation", type=float, default=None, metavar="DEG",
                   help="camera elevation above the horizon, in (-90, 90) (default: per shape, see --azimuth)")
    p.add_argument("--distance", type=float, default=None, metavar="D",
                   help="camera distance from the object centre; > 1 for the sphere, whose radius is 1 "
                        "(default: per shape, see --azimuth)")
    p.add_argument("--fov", type=float, default=None, metavar="DEG",
                   help="vertical field of view (default: per shape, see --azimuth)")
    p.add_argument("--ambient", type=float, default=0.25, metavar="IA",
                   help="ambient intensity Ia, with Ka = texture colour (default: %(default)s)")
    p.add_argument("--kd", type=float, default=0.85,
                   help="diffuse factor: Kd = kd * texture colour (default: %(default)s)")
    p.add_argument("--ks", type=float, default=0.25, help="specular reflectance Ks (default: %(default)s)")
    p.add_argument("--shininess", type=float, default=24.0, metavar="N",
                   help="specular exponent n (default: %(default)s)")
    p.add_argument("--model", choices=("blinn", "phong"), default="blinn",
                   help="specular term: Blinn-Phong (N.H)^n or Phong (R.V)^n (default: %(default)s)")
    p.add_argument("--background", default="0", metavar="V|R,G,B",
                   help="background colour in [0, 1]: one value or one per colour channel; with an alpha "
                        "texture the background is transparent unless a value for alpha is given too "
                        "(default: %(default)s)")
    p.add_argument("--supersample", type=int, default=2, metavar="K",
                   help="K x K rays per pixel, for antialiased silhouettes, 1 to 8 (default: %(default)s)")
    p.add_argument("--bit-depth", type=int, choices=(8, 16), default=8,
                   help="bits per channel of the output (default: %(default)s)")
    p.add_argument("--allow-large", action="store_true",
                   help="skip the free-memory check for huge outputs (default: off)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from render.scene import View, default_view, render

    h, w = parse_wh(args.size)
    if args.bump and args.normal_map:
        raise UsageError("--bump and --normal-map both set the shading normal; give one of them")
    if (args.texture is None) == (args.wang is None):
        raise UsageError("give a TEXTURE or --wang DIR (one of them)")
    if not 1 <= args.wang_tiles <= 64:
        raise UsageError(f"--wang-tiles must be between 1 and 64, got {args.wang_tiles}")
    inputs = [x for x in (args.texture, args.bump, args.normal_map) if x]
    check_output_arg(args.output, inputs=inputs, bit_depth=args.bit_depth, depth_source="--bit-depth 16")
    if args.wang is not None:
        texture = _wang_texture(args.wang, args.wang_tiles, args.layout_seed)
    else:
        texture, _depth = read_image_arg(args.texture, "texture")
    check_output_arg(args.output, inputs=inputs, channels=1 if texture.ndim == 2 else texture.shape[2])
    bump = normal_map = None
    if args.bump:
        bump, _ = read_image_arg(args.bump, "bump image")
    if args.normal_map:
        normal_map, _ = read_image_arg(args.normal_map, "normal map")
        channels = 1 if normal_map.ndim == 2 else normal_map.shape[2]
        if channels not in (3, 4):
            raise UsageError(f"normal map {args.normal_map}: needs RGB (3 channels, or 4 with an ignored "
                             f"alpha), got {'gray' if channels == 1 else f'{channels} channels'}")
    repeat = None if args.repeat is None else _floats(args.repeat, 2, "--repeat")
    light = _floats(args.light, 3, "--light")
    background = _floats(args.background, None, "--background")
    if any(not 0.0 <= b <= 1.0 for b in background):
        raise UsageError(f"--background values must lie in [0, 1], got {args.background}")
    background = background[0] if len(background) == 1 else background
    base = default_view(args.shape)
    view = View(
        azimuth=base.azimuth if args.azimuth is None else args.azimuth,
        elevation=base.elevation if args.elevation is None else args.elevation,
        distance=base.distance if args.distance is None else args.distance,
        fov=base.fov if args.fov is None else args.fov,
    )
    image = render(
        texture, args.shape, size=(h, w), filter=args.filter, wrap=args.wrap, repeat=repeat,
        bump=bump, bump_scale=args.bump_scale, normal_map=normal_map,
        normal_convention=args.normal_convention, light=light, light_intensity=args.light_intensity,
        view=view, ambient=args.ambient, kd=args.kd, ks=args.ks, shininess=args.shininess,
        model=args.model, background=background, supersample=args.supersample,
        allow_large=args.allow_large,
    )
    write_image_arg(args.output, image, bit_depth=args.bit_depth, inputs=inputs)
    if not args.quiet:
        import sys

        print(f"wrote {args.output} ({w}x{h}, {args.shape}, {args.filter}"
              f"{f', tile set {args.wang}' if args.wang else ''}"
              f"{', bump' if bump is not None else ''}{', normal map' if normal_map is not None else ''})",
              file=sys.stderr)
    return 0
