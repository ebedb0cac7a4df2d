"""Studies: measurements that answer one question each, with their own CLI."""
