"""The book every Q-learning course follows (Sutton and Barto, 2nd edition), its
figures reproduced from qlearn's learners (``qlearn book FIGURE``): chapter8.py has
Dyna's."""
