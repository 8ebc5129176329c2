"""The offline tool `tire-enveloping`: one small module per subcommand, calling the library."""
