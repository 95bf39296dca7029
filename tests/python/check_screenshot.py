"""Measures a screenshot of the Rerun viewer, as JSON, for tests/recording.rs.

    python check_screenshot.py FILE.png REGIONS_JSON

REGIONS_JSON maps a region name to {"box": [x0, y0, x1, y1], "colors": {name: [r, g, b]}},
the box in fractions of the image's width and height. For each region: its size in pixels,
the number of distinct colours, the pixels that are not the region's most common colour (its
background), and for each named colour the pixels within a small distance of it and their
bounding box (in fractions of the region, or null when there are none).
"""

import json
import sys

import numpy as np
from PIL import Image

TOLERANCE = 40  # per channel, for antialiased lines


def main():
    image = np.asarray(Image.open(sys.argv[1]).convert("RGB")).astype(np.int16)
    regions = json.loads(sys.argv[2])
    height, width, _ = image.shape
    out = {"width": width, "height": height, "regions": {}}
    for name, spec in regions.items():
        x0, y0, x1, y1 = spec["box"]
        part = image[int(y0 * height):int(y1 * height), int(x0 * width):int(x1 * width)]
        h, w, _ = part.shape
        flat = part.reshape(-1, 3)
        colors, counts = np.unique(flat, axis=0, return_counts=True)
        background = colors[np.argmax(counts)]
        found = {}
        for cname, rgb in spec.get("colors", {}).items():
            near = np.all(np.abs(part - np.array(rgb, dtype=np.int16)) <= TOLERANCE, axis=2)
            ys, xs = np.nonzero(near)
            found[cname] = {
                "pixels": int(near.sum()),
                "bbox": None if len(xs) == 0 else [
                    float(xs.min()) / w, float(ys.min()) / h, float(xs.max() + 1) / w, float(ys.max() + 1) / h
                ],
            }
        out["regions"][name] = {
            "pixels": int(h * w),
            "distinct_colors": int(len(colors)),
            "background": [int(c) for c in background],
            "foreground": int(np.any(flat != background, axis=1).sum()),
            "colors": found,
        }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
