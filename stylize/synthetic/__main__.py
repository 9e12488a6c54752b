"""``python -m stylize.synthetic`` rewrites the embedded database's files from the generator."""

from stylize.synthetic import write_database

for path in write_database():
    print(path)
