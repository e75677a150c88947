from skinrender.cli import main

raise SystemExit(main())
