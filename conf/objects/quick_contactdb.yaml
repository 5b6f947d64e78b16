# Objects of the library's 'quick_contactdb' set: the three real ContactDB objects the oracle's rules alone
# lifted most reliably (door knob 10/10, apple 8/10, cup 7/10; results/oracle/README.md). The quickstart did
# not learn on them within its budget (results/quickstart_learning.md).
set: quick_contactdb
