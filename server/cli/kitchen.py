"""``alan kitchen show`` (pictures of a kitchen) and ``alan kitchen check --json`` (per-setting self-check)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from core.catalog import catalog


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("kitchen", help="the simulated play kitchens: pictures and self-checks")
    commands = parser.add_subparsers(dest="kitchen_command", required=True)

    show = commands.add_parser("show", help="write PNGs of both cameras, object masks, robot mask and depth, "
                                          "and a contact sheet <kitchen>.png")
    show.add_argument("--kitchen", choices=catalog().kitchen_names, default="kitchen1")
    show.add_argument("--out", type=Path, required=True, help="directory for the PNGs")
    show.add_argument("--size", type=int, default=480, help="image height in pixels (width is 4/3 of it)")
    show.set_defaults(handler=_show)

    check = commands.add_parser("check", help="per setting: gymnasium check_env, expert success, reset error")
    check.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    check.add_argument("--seeds", type=int, default=10, help="expert episodes per setting")
    check.add_argument("--setting", action="append", metavar="KITCHEN/TARGET",
                       help="only these settings (repeatable), e.g. kitchen1/knife; default: all six")
    check.set_defaults(handler=_check)


def _show(args: argparse.Namespace) -> int:
    import numpy as np
    from PIL import Image
    from tqdm import tqdm

    from core.kitchen import KITCHENS, AlanKitchenEnv

    env = AlanKitchenEnv(kitchen=args.kitchen, target=KITCHENS[args.kitchen][0])
    env.reset(seed=0)
    args.out.mkdir(parents=True, exist_ok=True)
    size = (args.size, args.size * 4 // 3)
    palette = np.array([[230, 80, 60], [70, 170, 240], [250, 200, 60]], dtype=np.uint8)
    written, tiles = [], {}
    for camera in tqdm(env.cameras, desc=f"{args.kitchen} cameras", file=sys.stderr):
        frame = env.render_camera(camera, size=size, depth=True, pretty=True)
        rgb = frame["rgb"]
        overlay = rgb.astype(np.float32)
        for colour, mask in zip(palette, env.object_masks(camera, size).values(), strict=True):
            overlay[mask] = 0.4 * overlay[mask] + 0.6 * colour
        overlay[env.robot_mask(camera, size)] *= 0.35
        depth = frame["depth"]
        seen = depth[depth < 0.99 * depth.max()] if (depth < 0.99 * depth.max()).any() else depth  # not the sky
        near, far = np.percentile(seen, [1, 99])
        depth_image = (255 * (1 - np.clip((depth - near) / max(far - near, 1e-6), 0, 1))).astype(np.uint8)
        policy_rgb = env.render_camera(camera)["rgb"]
        for name, image in (("rgb", rgb), ("masks", overlay.astype(np.uint8)), ("depth", depth_image),
                            ("policy", policy_rgb)):
            path = args.out / f"{args.kitchen}_{camera}_{name}.png"
            Image.fromarray(image).save(path)
            written.append(str(path))
            tiles[camera, name] = image
    # One sheet for people: both cameras on top, the policy camera's masks and depth below.
    left, right = env.cameras
    policy = env.policy_camera
    depth_rgb = np.repeat(tiles[policy, "depth"][..., None], 3, axis=2)
    sheet = np.concatenate([np.concatenate([tiles[left, "rgb"], tiles[right, "rgb"]], axis=1),
                            np.concatenate([tiles[policy, "masks"], depth_rgb], axis=1)], axis=0)
    path = args.out / f"{args.kitchen}.png"
    Image.fromarray(sheet).save(path)
    written.append(str(path))
    env.close()
    print(json.dumps({"kitchen": args.kitchen, "policy_camera": env.policy_camera, "files": written}))
    return 0


def _check(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from core.kitchen import KITCHENS
    from core.kitchen.check import check_setting
    from core.runtime import configure_threads

    configure_threads()
    settings = [(kitchen, target) for kitchen, targets in KITCHENS.items() for target in targets]
    if args.setting:
        wanted = {tuple(item.split("/", 1)) for item in args.setting}
        unknown = wanted - set(settings)
        if unknown:
            print(f"unknown settings: {sorted('/'.join(item) for item in unknown)}", file=sys.stderr)
            return 2
        settings = [setting for setting in settings if setting in wanted]
    bar = tqdm(total=len(settings) * (args.seeds + 1), desc="kitchen check", file=sys.stderr)
    reports = []
    for kitchen, target in settings:
        reports.append(check_setting(kitchen, target, seeds=args.seeds, progress=lambda _: bar.update()))
    bar.close()
    result: dict[str, Any] = {
        "settings": {f"{report.kitchen}/{report.target}": report.to_dict() for report in reports},
        "all_passed": all(report.check_env_passed and report.expert_success_rate >= 0.9 for report in reports),
    }
    if args.json:
        print(json.dumps(result))
    else:
        for name, report in result["settings"].items():
            print(f"{name:18s} check_env={'ok' if report['check_env_passed'] else 'FAIL'} "
                  f"expert={report['expert_success_rate']:.0%} prior_error={100 * report['prior_error_m']:.1f}cm "
                  f"reach_error={100 * report['reset_reach_error_m']:.1f}cm")
    return 0 if result["all_passed"] else 1
