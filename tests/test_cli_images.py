import cv2
import numpy as np

from wmhri import artefacts
from wmhri.task import STATE_NAMES


def test_generate_images_writes_bank_and_sheet(cli, tmp_path):
    out, plot = tmp_path / "images.h5", tmp_path / "sheet.png"
    r = cli("generate-images", "--per-state", "5", "--size", "32", "--out", out, "--plot", plot)
    assert r.exit_code == 0, r.output
    art = artefacts.read(out, "images")
    assert art["images"].shape == (60, 32, 32, 3)
    assert np.bincount(art["state"]).tolist() == [5] * 12
    assert np.bincount(art["state"][art["split"] == 1]).tolist() == [1] * 12
    sheet = cv2.imread(str(plot))
    assert sheet is not None and sheet.shape[0] > 12 * 32


def test_bad_option_writes_nothing(cli, tmp_path):
    out = tmp_path / "images.h5"
    r = cli("generate-images", "--per-state", "0", "--out", out)
    assert r.exit_code == 2
    assert r.stderr.strip().splitlines() == ["error: --per-state must be >= 1, got 0"]
    assert not out.exists()


def _photo_dir(root, skip=None):
    rng = np.random.default_rng(0)
    for name in STATE_NAMES:
        if name == skip:
            continue
        (root / name).mkdir(parents=True)
        for i in range(2):
            cv2.imwrite(
                str(root / name / f"{i}.png"), rng.integers(0, 255, (80, 100, 3), dtype=np.uint8)
            )


def test_from_dir_imports_photos(cli, tmp_path):
    _photo_dir(tmp_path / "photos")
    out = tmp_path / "images.h5"
    r = cli(
        "generate-images",
        "--from-dir",
        tmp_path / "photos",
        "--out",
        out,
        "--plot",
        tmp_path / "p.png",
    )
    assert r.exit_code == 0, r.output
    art = artefacts.read(out)
    assert art["images"].shape == (24, 64, 64, 3)
    assert art.params["from_dir"] == str(tmp_path / "photos")


def test_from_dir_errors_name_the_path(cli, tmp_path):
    root = tmp_path / "photos"
    _photo_dir(root, skip="handover-holding2")
    out = tmp_path / "images.h5"
    r = cli("generate-images", "--from-dir", root, "--out", out)
    assert r.exit_code == 1 and "handover-holding2" in r.stderr and not out.exists()
    (root / "handover-holding2").mkdir()
    (root / "handover-holding2" / "a.png").write_bytes(b"garbage")
    r = cli("generate-images", "--from-dir", root, "--min-per-state", "1", "--out", out)
    assert r.exit_code == 1 and "unreadable image" in r.stderr and "a.png" in r.stderr
    (root / "pointing").mkdir()
    r = cli("generate-images", "--from-dir", root, "--out", out)
    assert "unknown state folder 'pointing'" in r.stderr and not out.exists()


def test_existing_output_survives_a_failure(cli, tmp_path, tiny_bank):
    out = tmp_path / "images.h5"
    out.write_bytes(tiny_bank.read_bytes())
    before = out.read_bytes()
    r = cli("generate-images", "--from-dir", tmp_path / "nowhere", "--out", out)
    assert r.exit_code == 1 and r.stderr.startswith("error: --from-dir")
    assert out.read_bytes() == before


def test_inspect(cli, tiny_bank, tmp_path):
    r = cli("inspect", tiny_bank)
    assert r.exit_code == 0 and "images" in r.stdout and "(72, 64, 64, 3)" in r.stdout
    bad = tmp_path / "x.txt"
    bad.write_text("hello")
    r = cli("inspect", bad)
    assert r.exit_code == 1 and len(r.stderr.strip().splitlines()) == 1


def test_help_lists_only_working_commands(cli):
    r = cli("--help")
    assert r.exit_code == 0 and "generate-images" in r.stdout


def test_output_path_problems_are_caught_before_any_write(cli, tmp_path):
    out = tmp_path / "new" / "images.h5"
    a_file = tmp_path / "file"
    a_file.write_text("x")
    r = cli("generate-images", "--per-state", "1", "--out", out, "--plot", a_file / "p.png")
    assert r.exit_code == 1 and "is a file, not a folder" in r.stderr
    r = cli("generate-images", "--per-state", "1", "--out", out, "--plot", out / "p.png")
    assert r.exit_code == 1 and "inside another output" in r.stderr
    assert not (tmp_path / "new").exists()


def test_negative_seed_is_a_usage_error(cli, tmp_path):
    r = cli("generate-images", "--seed", "-1", "--out", tmp_path / "i.h5")
    assert r.exit_code == 2 and r.stderr.startswith("error: --seed")


def _halves(h, w, top, bottom):
    img = np.empty((h, w, 3), np.uint8)
    img[: h // 2], img[h // 2 :] = top, bottom
    return img


def test_from_dir_imports_photos_as_users_have_them(cli, tmp_path):
    """Mixed sizes and aspects, .JPG, greyscale, RGBA and an EXIF-rotated JPEG."""
    from PIL import Image

    root = tmp_path / "photos"
    _photo_dir(root)
    red, blue = (230, 20, 20), (20, 20, 230)
    odd = root / STATE_NAMES[0]
    cv2.imwrite(str(odd / "big.JPG"), _halves(300, 500, red, blue)[..., ::-1].copy())
    cv2.imwrite(str(odd / "grey.png"), np.full((40, 30), 200, np.uint8))
    rgba = np.zeros((50, 50, 4), np.uint8)
    rgba[..., 2], rgba[:25, :, 3], rgba[25:, :, 3] = 255, 255, 0  # red, bottom transparent
    cv2.imwrite(str(odd / "alpha.png"), rgba)
    exif = Image.Exif()
    exif[0x0112] = 3  # orientation: stored upside down, shown rotated by 180 degrees
    Image.fromarray(_halves(64, 64, red, blue)).save(odd / "rotated.jpg", exif=exif.tobytes())
    out = tmp_path / "images.h5"
    r = cli("generate-images", "--from-dir", root, "--size", "32", "--out", out, "--plot",
            tmp_path / "p.png")  # fmt: skip
    assert r.exit_code == 0, r.stderr
    art = artefacts.read(out)
    assert art["images"].shape == (28, 32, 32, 3)
    first = {name: i for i, name in enumerate(["0.png", "1.png", "alpha.png", "big.JPG",
                                               "grey.png", "rotated.jpg"])}  # fmt: skip
    img = {name: art["images"][i] for name, i in first.items()}
    assert np.allclose(img["grey.png"], 200, atol=1)
    assert np.allclose(img["alpha.png"][2, 16], [255, 0, 0], atol=2)  # opaque red
    assert np.allclose(img["alpha.png"][29, 16], [255, 255, 255], atol=2)  # over white
    assert np.allclose(img["big.JPG"][2, 16], red, atol=12)  # centre crop keeps both halves
    assert np.allclose(img["big.JPG"][29, 16], blue, atol=12)
    assert np.allclose(img["rotated.jpg"][2, 16], blue, atol=12)  # EXIF applied: blue on top
    assert art.params["crop"] == "center"


def test_from_dir_letterbox_and_too_few_photos(cli, tmp_path):
    root = tmp_path / "photos"
    _photo_dir(root)
    wide = root / STATE_NAMES[0] / "wide.png"
    cv2.imwrite(str(wide), np.full((20, 80, 3), 255, np.uint8))
    out = tmp_path / "images.h5"
    r = cli("generate-images", "--from-dir", root, "--size", "32", "--crop", "none", "--out", out,
            "--plot", tmp_path / "p.png")  # fmt: skip
    assert r.exit_code == 0, r.stderr
    boxed = artefacts.read(out)["images"][2]  # wide.png sorts after 0.png, 1.png
    assert boxed[0, 16].max() == 0 and boxed[16, 16].min() == 255  # black bars, white photo
    out2 = tmp_path / "images2.h5"
    r = cli("generate-images", "--from-dir", root, "--min-per-state", "3", "--out", out2)
    assert r.exit_code == 1 and not out2.exists()
    assert STATE_NAMES[1] in r.stderr and "--min-per-state 3" in r.stderr
    r = cli("generate-images", "--from-dir", root, "--min-per-state", "0", "--out", out2)
    assert r.exit_code == 2 and "--min-per-state" in r.stderr
