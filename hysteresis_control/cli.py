"""``hysteresis-control`` command line (subcommands are added as the tools land)."""

import argparse


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="hysteresis-control")
    parser.parse_args(argv)
    return 0
