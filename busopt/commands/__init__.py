"""The commands of the ``busopt`` executable, one module per command.

Each module's ``main(args)`` reads the config (:func:`busopt.config.load_config`, with the
``--set`` overrides), calls the library's API with plain domain arguments, writes the output
folder (files and figures: all of it or nothing, :func:`busopt.outputs.output_folder`) and prints
the summary; it returns the exit status. :mod:`busopt.cli` only parses the command line. Data flows
one way: commands import the computation and plotting modules, never the reverse.
"""
