from skinrender.cli import entry

entry()
