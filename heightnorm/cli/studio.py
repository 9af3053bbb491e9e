"""``heightnorm studio``: the live filter window, a local web page (see docs/studio.md)."""

from __future__ import annotations

import sys
import threading

from .common import byte_size, device_parent, error, integer_in, make_out_dir


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "studio", parents=[device_parent()],
        help="live filter window: every option, a lit preview and the command line",
        description="Serve a local web page on 127.0.0.1 with every option of 'heightnorm "
                    "normal', the normal map and a lit preview updated as you move the "
                    "sliders, and the command line that reproduces the settings. Save writes "
                    "the map as 'heightnorm normal' would: '<stem>_normal.png' beside IMAGE "
                    "(an uploaded image: in the current folder) or in --out-dir, never "
                    "replacing a file without asking. Stop with Ctrl-C.")
    p.add_argument("image", nargs="?", metavar="IMAGE",
                   help="image or height map to open (one can also be opened or dropped on "
                        "the page)")
    p.add_argument("--port", type=integer_in(0, 65535), default=0, metavar="N",
                   help="TCP port (default: a free one)")
    p.add_argument("--host", default=None, metavar="ADDR",
                   help="listen on ADDR instead of 127.0.0.1: other machines on that network "
                        "can then reach the page (they still need the URL's token)")
    p.add_argument("--no-browser", action="store_true",
                   help="print the URL but do not open a browser")
    p.add_argument("--out-dir", metavar="DIR",
                   help="Save writes into DIR (created if missing) instead of beside the image")
    p.add_argument("--max-upload", type=byte_size, default=256 << 20, metavar="SIZE",
                   help="largest image the page may upload, e.g. 64M or 1G (default: 256M)")


def run(args) -> int:
    from ..studio.api import Studio, StudioError
    from ..studio.server import StudioServer

    host = args.host or "127.0.0.1"
    if args.host is not None and args.host not in ("127.0.0.1", "localhost"):
        print(f"heightnorm: warning: --host {args.host}: the studio is reachable from other "
              f"machines on that network; anyone with the URL (its token) can read the image "
              f"and write maps into the save folder", file=sys.stderr)
    if args.out_dir:
        make_out_dir(args.out_dir)
    studio = Studio(out_dir=args.out_dir, device=args.device)
    try:
        if args.image is not None:
            try:
                studio.load_file(args.image)
            except StudioError as exc:
                error(str(exc))
                return 1
        try:
            server = StudioServer(studio, host=host, port=args.port, max_upload=args.max_upload)
        except OSError as exc:
            raise OSError(f"--port {args.port}: cannot listen on {host} "
                          f"({exc.strerror or exc})") from None
        with server:
            print(f"heightnorm studio: {server.url}", flush=True)
            print(f"heightnorm studio: Save writes into {studio.save_folder()}; Ctrl-C stops",
                  file=sys.stderr, flush=True)
            if not args.no_browser:
                import webbrowser
                threading.Thread(target=webbrowser.open, args=(server.url,),
                                 daemon=True).start()
            try:
                server.serve_forever(poll_interval=0.2)
            except KeyboardInterrupt:
                print("heightnorm studio: stopped", file=sys.stderr, flush=True)
        return 0
    finally:
        studio.close()
