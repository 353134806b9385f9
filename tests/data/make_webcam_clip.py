"""Make tests/data/webcam_clip.avi and record MediaPipe's landmarks on it (webcam_landmarks.jsonl).

Run once, by hand; armik's tests read the two files and never run this script. Two steps, since
no current MediaPipe wheel ships the pose model but an old one does:

1. In a scratch environment with ``pip install mediapipe==0.10.21 scikit-image`` (that wheel
   carries ``pose_detection.tflite`` and ``pose_landmark_full.tflite`` for its legacy
   ``mp.solutions.pose``)::

       python tests/data/make_webcam_clip.py clip /tmp/pose_landmarker_full.task

   writes the clip, and a Tasks-API model bundle made of those two models (with the input
   normalisation metadata the Tasks graphs read: [-1, 1] for the detector, [0, 1] for the
   landmark model, as the legacy graphs feed them).
2. In armik's environment (``pip install -e '.[webcam]'``)::

       python tests/data/make_webcam_clip.py record /tmp/pose_landmarker_full.task

   runs MediaPipe's ``PoseLandmarker`` (Tasks API, video mode, as armik runs it) on the clip and
   writes one line per frame: ``{"t": s, "pose_world_landmarks": [...]}``, the result's world
   landmarks (a list of poses, each 33 landmarks with x, y, z in metres, visibility, presence).

The clip: scikit-image's public-domain "astronaut" portrait (a person facing the camera, both
shoulders and arms in view, the hands at the bottom edge), turned in the image plane from -20° to
+20° while it shrinks and slides, as a webcam sees an operator who leans and moves; then frames
with nobody in them.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent
CLIP = HERE / "webcam_clip.avi"
RECORDING = HERE / "webcam_landmarks.jsonl"
FPS = 10.0
SIZE = 256
PERSON_FRAMES = 24
EMPTY_FRAMES = 6


def frames() -> list[np.ndarray]:
    """The clip's RGB frames: the portrait turning, shrinking and sliding, then an empty scene."""
    from skimage import data

    portrait = cv2.resize(data.astronaut(), (SIZE, SIZE), interpolation=cv2.INTER_AREA)
    out = []
    for i in range(PERSON_FRAMES):
        s = i / (PERSON_FRAMES - 1)
        angle_deg = -20.0 + 40.0 * s
        warp = cv2.getRotationMatrix2D((SIZE / 2, SIZE / 2), angle_deg, 1.0 - 0.15 * s)
        warp[0, 2] += 12.0 * s
        out.append(cv2.warpAffine(portrait, warp, (SIZE, SIZE), borderValue=(90, 90, 90)))
    empty = np.full((SIZE, SIZE, 3), 90, dtype=np.uint8)
    out.extend(empty.copy() for _ in range(EMPTY_FRAMES))
    return out


def make_clip_and_bundle(bundle: Path) -> None:
    """Step 1 (legacy MediaPipe): the clip, and its bundled pose models as a ``.task`` file."""
    import mediapipe
    from mediapipe.tasks.python.metadata.metadata_writers import (
        metadata_writer,
        model_asset_bundle_utils,
        writer_utils,
    )

    writer = cv2.VideoWriter(str(CLIP), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (SIZE, SIZE))
    for rgb in frames():
        writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    writer.release()

    modules = Path(mediapipe.__file__).parent / "modules"

    def with_metadata(model: Path, mean: float, std: float) -> bytes:
        buffer = bytearray(model.read_bytes())
        md = metadata_writer.MetadataWriter.create(buffer).add_general_info(model.stem)
        md.add_image_input(norm_mean=[mean], norm_std=[std])
        for i in range(len(writer_utils.get_output_tensor_types(buffer))):
            md.add_feature_output(name=f"output_{i}")
        return bytes(md.populate()[0])

    model_asset_bundle_utils.create_model_asset_bundle(
        {
            "pose_detector.tflite": with_metadata(
                modules / "pose_detection" / "pose_detection.tflite", 127.5, 127.5
            ),
            "pose_landmarks_detector.tflite": with_metadata(
                modules / "pose_landmark" / "pose_landmark_full.tflite", 0.0, 255.0
            ),
        },
        str(bundle),
    )


def record(bundle: Path) -> int:
    """Step 2 (current MediaPipe, Tasks API): the landmarks of every frame of the clip."""
    import mediapipe as mp
    from mediapipe.tasks.python import vision

    landmarker = vision.PoseLandmarker.create_from_options(
        vision.PoseLandmarkerOptions(
            base_options=mp.tasks.BaseOptions(model_asset_path=str(bundle)),
            running_mode=vision.RunningMode.VIDEO,
        )
    )
    capture = cv2.VideoCapture(str(CLIP))
    lines = []
    while True:
        ok, bgr = capture.read()
        if not ok:
            break
        t_ms = round(capture.get(cv2.CAP_PROP_POS_MSEC))
        image = mp.Image(
            image_format=mp.ImageFormat.SRGB, data=cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        )
        result = landmarker.detect_for_video(image, t_ms)
        poses = [
            [
                {
                    "x": round(lm.x, 5),
                    "y": round(lm.y, 5),
                    "z": round(lm.z, 5),
                    "visibility": round(lm.visibility, 4),
                    "presence": round(lm.presence, 4),
                }
                for lm in pose
            ]
            for pose in result.pose_world_landmarks
        ]
        lines.append({"t": t_ms / 1000.0, "pose_world_landmarks": poses})
    capture.release()
    landmarker.close()
    with RECORDING.open("w", encoding="utf-8") as out:
        for line in lines:
            out.write(json.dumps(line, separators=(",", ":")) + "\n")
    people = sum(1 for line in lines if line["pose_world_landmarks"])
    sys.stdout.write(f"{len(lines)} frames, {people} with a person\n")
    return 0


def main(argv: list[str]) -> int:
    """``clip BUNDLE`` (step 1) or ``record BUNDLE`` (step 2)."""
    if len(argv) != 2 or argv[0] not in ("clip", "record"):
        sys.stderr.write(__doc__ or "")
        return 2
    if argv[0] == "clip":
        make_clip_and_bundle(Path(argv[1]))
        return 0
    return record(Path(argv[1]))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
