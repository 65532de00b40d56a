"""Accounts: create, find, authenticate."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.errors import Conflict, InvalidInput
from app.core.security import hash_password, verify_password
from app.models.users import UserCreate, UserPublic
from app.store.tables import Patient, User

# Verified against when the username is unknown, so a login takes as long either way.
_DUMMY_HASH = hash_password("not-a-real-password")


def to_public(user: User) -> UserPublic:
    return UserPublic.model_validate(
        {"id": user.id, "username": user.username, "role": user.role, "patient_id": user.patient_id,
         "created_at": user.created_at}
    )  # fmt: skip


def create_user(db: Session, data: UserCreate, must_change_password: bool = False) -> User:
    """A new account; `must_change_password`: its password was made by the server (the first start's)."""
    if db.scalar(select(User).where(User.username == data.username)) is not None:
        raise Conflict(f"username {data.username!r} is taken", field="username")
    if data.patient_id is not None and db.get(Patient, data.patient_id) is None:
        raise InvalidInput(f"patient_id: no patient {data.patient_id}", field="body.patient_id")
    user = User(
        username=data.username,
        password_hash=hash_password(data.password),
        role=data.role,
        patient_id=data.patient_id,
        must_change_password=must_change_password,
    )
    db.add(user)
    db.commit()
    return user


def list_users(db: Session) -> list[User]:
    return list(db.scalars(select(User).order_by(User.id)))


def authenticate(db: Session, username: str, password: str) -> User | None:
    user = db.scalar(select(User).where(User.username == username, User.active.is_(True)))
    if user is None:
        verify_password(password, _DUMMY_HASH)
        return None
    return user if verify_password(password, user.password_hash) else None


def count_users(db: Session) -> int:
    return len(list(db.scalars(select(User.id))))
