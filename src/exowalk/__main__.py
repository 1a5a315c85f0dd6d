from exowalk.cli import main

main()
