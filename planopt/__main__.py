from planopt.cli import main

raise SystemExit(main())
