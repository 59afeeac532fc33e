"""Root of the test folders: pytest puts this folder on sys.path (rootdir-based imports), so
every test folder can import the shared helpers kept here (`fp32_tolerance`)."""
