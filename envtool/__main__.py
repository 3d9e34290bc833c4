from envtool.cli.main import cli

cli()
