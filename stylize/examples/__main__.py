"""``python -m stylize.examples`` rewrites the embedded database's files from the generator."""

from stylize.examples import write_database

for path in write_database():
    print(path)
