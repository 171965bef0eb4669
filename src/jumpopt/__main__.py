from jumpopt.app.cli import main

raise SystemExit(main())
