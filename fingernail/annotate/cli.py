"""``fingernail-annotate``: click the training contours of a recorded session in the browser."""

from __future__ import annotations

import argparse
import logging
import sys
import webbrowser
from pathlib import Path

from fingernail.io.errors import DataError

DESCRIPTION = """\
Serve a local page for clicking the finger and nail contours of a session's images, and open
it in the browser. By default the images are those the workflow asked for: the chosen training
images of results/{subject}/{finger}_{led}/training.parquet and any image of
annotations_needed.json there. Each save writes SESSION_DIR/annotations/NNNNNN.json in the data
contract; the workflow then uses those clicks instead of asking again.

On the page: click the finger contour (open, around the outside edge of the finger), press Enter,
then click the nail contour (closed, along the nail edge inside the free margin). The smoothed
landmarks are drawn as you click, with the workflow's own checks.
"""

EPILOG = """\
keys on the page:
  Enter           finger done, go on to the nail      Tab   switch between finger and nail
  u, Ctrl+Z       undo (a click, a move, a deletion)   Backspace  delete the last point
  s, Ctrl+S       save                                 n, →  next image    p, ←  previous image
  f               fit the image to the window          + -   zoom          wheel: zoom, drag: pan
  drag a point    move it                              Shift+click a point: delete it

example:
  fingernail-annotate data/raw/S01/index_white
  fingernail-annotate data/raw/S01/index_white --images 12,345,000678.png --annotator "A. Person"
"""


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fingernail-annotate", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("session_dir", metavar="SESSION_DIR", help="a recorded session, data/raw/{subject}/{finger}_{led}")
    p.add_argument("--images", metavar="LIST",
                   help="images to annotate instead of the workflow's list: numbers or names separated by "
                        "commas or spaces (12,000345.png), or 'all'")
    p.add_argument("--results", default="results", metavar="DIR",
                   help="the workflow's results root, for the default list (default: results)")
    p.add_argument("--config", metavar="FILE",
                   help="workflow configuration whose analysis.smoothing the preview follows "
                        "(default: config/config.yaml when it exists)")
    p.add_argument("--interpolation", choices=("linear", "spline", "smoothing_spline"),
                   help="override the configuration's contour interpolation")
    p.add_argument("--snap-radius", type=float, metavar="PX", help="override the configuration's snap radius (0: off)")
    p.add_argument("--annotator", default="", help="your name, written into each annotation (also editable on the page)")
    p.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1, this machine only)")
    p.add_argument("--port", type=int, default=0, help="port (default: any free port)")
    p.add_argument("--no-browser", action="store_true", help="print the address instead of opening a browser")
    return p


def settings_of(args: argparse.Namespace):
    """The :class:`~fingernail.annotate.work.PreviewSettings` of the command line."""
    from dataclasses import replace

    from fingernail.annotate.work import PreviewSettings

    config = Path(args.config) if args.config else Path("config/config.yaml")
    if args.config and not config.is_file():
        raise DataError(config, "configuration file not found")
    settings = PreviewSettings.from_config(config) if config.is_file() else PreviewSettings()
    if args.interpolation:
        settings = replace(settings, interpolation=args.interpolation)
    if args.snap_radius is not None:
        settings = replace(settings, snap_radius_px=args.snap_radius)
    return settings


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from fingernail.annotate.server import AnnotationServer
    from fingernail.annotate.work import AnnotationWork, parse_image_list, results_dir_of
    from fingernail.io import read_session

    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        session = read_session(args.session_dir)
        images = parse_image_list(args.images, session.n_images) if args.images else None
        work = AnnotationWork(args.session_dir, images, results_dir_of(session, args.results), settings_of(args))
        server = AnnotationServer(work, args.host, args.port, args.annotator)
    except (DataError, ValueError, OSError) as exc:
        print(f"fingernail-annotate: {exc}", file=sys.stderr)
        return 2
    todo = sum(not e.annotated for e in work.entries)
    print(f"{session.id}: {len(work.entries)} image(s), {todo} not yet annotated; preview "
          f"{work.settings.interpolation}, snap {work.settings.snap_radius_px:g} px")
    print(f"annotation page: {server.url}  (Ctrl+C stops)", flush=True)
    if not args.no_browser:
        webbrowser.open(server.url)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
