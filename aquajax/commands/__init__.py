"""The console scripts, one module each: parse the command line, call the library, print."""
