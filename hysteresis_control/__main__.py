from hysteresis_control.cli import main

raise SystemExit(main())
