from lmisafe.cli.entry import main

main()
