from jumpopt.app.cli import main

if __name__ == "__main__":            # a guarded main script: the process pool may be used (jumpopt.workers)
    raise SystemExit(main())
